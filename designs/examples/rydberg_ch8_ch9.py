"""Rydberg ch. 8 and 9: describing functions, feed-forward and the Takahashi rules (rydberg_ch8-9_appendix.md §1, §2, §4).

Printed numbers are checked against the describing-function library and the §7.1 / Appendix-1
servos; rows whose reference is the digest's own derivation ([D], not printed in the book) say so.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from workbench.analysis import analyse_loop, analyse_position_loop, evaluate
from workbench.analysis.describing_functions import Saturation, Threshold
from workbench.analysis.references import Sine, Step
from workbench.analysis.simulation import simulate
from workbench.controllers import PID, ServoController, VelocityFeedForward
from workbench.reproduction import Comparison, load_example
from workbench.tuning import critical_gain, takahashi

RATED_CURRENT = 0.05


def _section_7_1():
    """The §7.1 servo of the sibling example (one definition of its parameters)."""
    return load_example(Path(__file__).with_name("rydberg_7_1.py"))


def _appendix_servo():
    from workbench.design import load_design
    return load_design(Path(__file__).parents[1] / "rydberg_appendix1.toml").servo


def _threshold_phase_lag(amplitude_fraction: float) -> float:
    """Phase lag (deg) of a 1 % iN total-width threshold at an input amplitude (fraction of iN)."""
    gain = Threshold(width=0.01 * RATED_CURRENT).gain(amplitude_fraction * RATED_CURRENT)
    return -math.degrees(math.atan2(gain.imag, gain.real))


def comparisons() -> list[Comparison]:
    rows = [
        Comparison("§8 eq. (8-4): saturation S/M = 1.0 ⇒ Gdf", 1.0, Saturation(limit=1.0).gain(1.0).real),
        Comparison("§8 eq. (8-4): saturation S/M = 0.4 ⇒ Gdf", 0.5, Saturation(limit=0.4).gain(1.0).real,
                   note="the book rounds 0.4954"),
        Comparison("§8.2.3: 1 % iN threshold 'gives a phase shift less than 2 degrees' (at 10 % iN amplitude)", 2.0,
                   _threshold_phase_lag(0.1), "deg", tolerance=0.0,
                   note="the book's bound holds only above about 18 % iN amplitude (0.36° at 100 %); "
                        "at 10 % the lag is 3.5°"),
    ]
    section = _section_7_1()
    servo = section.servo()
    point = servo.operating_point(position=0.2)
    kp = section.AMPLIFIER * section.TRANSDUCER
    plain = analyse_loop(servo, ServoController(pid=PID(kp=kp)), point)
    forward = analyse_loop(servo, ServoController(pid=PID(kp=kp), feedforward=(
        VelocityFeedForward.from_loop_gain(kp, 20.0, 1000.0),)), point)
    omega = 2 * math.pi * 1.0
    lag = [-math.degrees(np.angle(evaluate(a.loop.channel("position", "reference"), omega)[0]))
           for a in (plain, forward)]
    rows += [
        Comparison("§9.2: Kv of the §7.1 servo used with Gff = s/Kv", 20.0, plain.K_v, "1/s"),
        Comparison("§9.2 [D]: tracking lag at 1 Hz without feed-forward", 17.5, lag[0], "deg",
                   note="digest's derivation (ωh = 129 rad/s), not printed in the book"),
        Comparison("§9.2 [D]: tracking lag at 1 Hz with Gff = s/Kv, ωf = 1000 rad/s", 0.07, lag[1], "deg",
                   tolerance=0.5, note="digest's derivation, not printed; the book says 'a very small phase lag'"),
    ]
    appendix = _appendix_servo()
    centre = appendix.operating_point(position=0.5)
    critical = critical_gain(appendix, centre)
    design = takahashi(appendix, centre, sample_time=1e-3)
    kf = appendix.transducer_gain
    rows += [
        Comparison("§9.3.4 [D]: critical P gain of the Appendix servo", 0.0924, critical.gain / kf, "A/V",
                   note="digest's derivation (Kv,crit = 2δhωh), not printed"),
        Comparison("§9.3.4 [D]: oscillation period at the critical gain", 0.0666, critical.period, "s",
                   note="digest's derivation (2π/ωh), not printed"),
        Comparison("§9.3.4 [D]: Takahashi KP at Ts = 1 ms", 0.0546, design.controller.pid.kp / kf, "A/V",
                   note="digest's derivation, not printed"),
        Comparison("§9.3.4 [D]: P-only amplitude margin of the Takahashi KP", 4.6,
                   analyse_position_loop(appendix, design.controller.pid.kp / kf, centre).gain_margin.value_db, "dB",
                   note="digest's derivation: the rules are aggressive for a lightly damped loop"),
    ]
    return rows


SINE_AMPLITUDE, SINE_FREQUENCY, SINE_CENTRE = 0.01, 2 * math.pi, 0.2  # m, rad/s (1 Hz), m: not given in §9.2


@functools.cache
def sine_responses() -> dict:
    """Nonlinear §7.1 servo following a 1 Hz sine command, without and with Gff = s/Kv (ωf = 1000 rad/s)."""
    section = _section_7_1()
    servo = section.servo()
    kp = section.AMPLIFIER * section.TRANSDUCER
    controllers = {"without feed-forward": ServoController(pid=PID(kp=kp)),
                   "with feed-forward Gff = s/Kv": ServoController(pid=PID(kp=kp), feedforward=(
                       VelocityFeedForward.from_loop_gain(kp, 20.0, 1000.0),))}
    command = Sine(amplitude=SINE_AMPLITUDE, frequency=SINE_FREQUENCY, offset=SINE_CENTRE)
    return {label: simulate(servo, controller, command, 3.0, output_interval=1e-3)
            for label, controller in controllers.items()}


def figures() -> list:
    """Figs 9-3 and 9-4 (feed-forward on a sine command) and the step response of the Takahashi PID."""
    from workbench.report.figures import Curve, Panel, panels_figure
    responses = sine_responses()
    first = next(iter(responses.values()))
    time_curves = [Curve("command X", first.time, 1e3 * (first.reference - SINE_CENTRE), ":")]
    time_curves += [Curve(f"output Y, {label}", r.time, 1e3 * (r.output("position") - SINE_CENTRE))
                    for label, r in responses.items()]
    errors = [Curve(label, r.time, 1e3 * (r.reference - r.output("position"))) for label, r in responses.items()]
    sine = panels_figure([Panel("position about 0.2 m [mm]", time_curves), Panel("error X − Y [mm]", errors)],
                         "time [s]")
    settled = {label: r.time >= 1.0 for label, r in responses.items()}
    lissajous = panels_figure([Panel("output Y [mm]", [
        Curve(label, 1e3 * (r.reference[settled[label]] - SINE_CENTRE),
              1e3 * (r.output("position")[settled[label]] - SINE_CENTRE)) for label, r in responses.items()]
        + [Curve("Y = X", [-10, 10], [-10, 10], ":")])], "command X [mm] (after 1 s)")
    appendix = _appendix_servo()
    centre = appendix.operating_point(position=0.5)
    design = takahashi(appendix, centre, sample_time=1e-3)
    step = simulate(appendix, design.controller, Step(amplitude=0.01, initial=0.5), 1.0)
    pid = panels_figure([Panel("position [mm]", [Curve("command", step.time, 1e3 * step.reference, ":"),
                                                  Curve("piston", step.time, 1e3 * step.output("position"))]),
                         Panel("valve current [mA]", [Curve("current", step.time, 1e3 * step.inputs[:, 0])])],
                        "time [s]")
    return [("Fig 9-3: §7.1 servo following a 1 Hz sine command without and with feed-forward (nonlinear)", sine),
            ("Fig 9-4: output Y against command X without and with feed-forward", lissajous),
            ("§9.3.4: step response of the Takahashi PID (Ts = 1 ms) on the Appendix-1 servo (nonlinear)", pid)]


if __name__ == "__main__":
    for comparison in comparisons():
        row = comparison.row()
        print(f"{row['quantity']:70s} {row['published']:9.4g} {row['computed']:9.4g} {'ok' if row['ok'] else 'NO'}")
