"""Rydberg, Appendix 1, as a design script: the same design as ``rydberg_appendix1.toml``, built with the API.

Run ``python designs/rydberg_appendix1.py [FOLDER]``: it sizes the servo from the requirements, tunes
the P gain for the 6 dB amplitude margin, certifies every spec on the exact analysis of the sized
nonlinear plant, writes the same report pair as ``workbench tune designs/rydberg_appendix1.toml``
(``FOLDER/index.html`` and ``results.json``, default ``reports/rydberg_appendix1_script``) and prints
the loop measures and the verdicts.
"""

from __future__ import annotations

import sys

from workbench.controllers import PID, ServoController
from workbench.design import Design, TunerSettings
from workbench.run import run_and_report
from workbench.sizing import PositionServoRequirements, size_position_servo
from workbench.specs import BandwidthSpec, GainMarginSpec, StaticStiffnessSpec

REQUIREMENTS = PositionServoRequirements(
    max_load_force=28e3, moving_mass=900.0, max_velocity=0.75, supply_pressure=21e6, bulk_modulus=1.0e9,
    stroke=1.0, bandwidth=12.0, amplitude_margin_db=6.0, rated_valve_drop=70e5, rated_current=0.050,
    transducer_gain=10.0, stiffness_load_force=10e3, allowed_position_error=2.0e-3, threshold_error=0.5e-3,
)


def design() -> Design:
    """The Appendix-1 design: sized plant, P controller with kp = Ksa·Kf tunable in [0.01, 10] A/m."""
    sizing = size_position_servo(REQUIREMENTS)
    return Design(
        name="rydberg_appendix1", title="Rydberg Appendix 1 — linear position servo, P control",
        description="design script", source=__file__, sha256="", servo=sizing.servo(), sizing=sizing,
        controller=ServoController(pid=PID(kp=0.2, bounds={"kp": (0.01, 10.0)})),
        specs=(GainMarginSpec(limit=6.0), BandwidthSpec(limit=12.0, hard=False), StaticStiffnessSpec(limit=5e6)),
        positions=(0.5,), step=1e-3, duration=1.0, tuner=TunerSettings(objective="loop_gain"),
    )


def main(folder: str = "reports/rydberg_appendix1_script") -> dict:
    results = run_and_report(design(), folder)
    print(f"wrote {folder}/index.html and {folder}/results.json")
    loop = results["loop"]
    print(f"K_v = {loop['K_v']:.4g} 1/s, gain margin = {loop['gain_margin_db']:.3f} dB, "
          f"static stiffness = {loop['static_stiffness_N_per_m']:.4g} N/m")
    for spec in results["specs"]:
        print(f"  {'ok  ' if spec['passed'] else 'FAIL'} {spec['kind']:18s} {spec['value']:.4g} vs {spec['limit']:.4g} "
              f"{spec['unit']}")
    return results


if __name__ == "__main__":
    main(*sys.argv[1:2])
