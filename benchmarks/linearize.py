"""Linearization: exact CasADi Jacobian against python-control's finite-difference ``linearize``.

Run ``python benchmarks/linearize.py``. Both linearize the same nonlinear servo (asymmetric
cylinder, second-order valve, friction) at the same operating point, in the same run; the
script prints the time per linearization of each, their ratio, and each one's largest error
against the exact Jacobian (scaled by the state and input magnitudes).
"""

from __future__ import annotations

import timeit

import control
import numpy as np

from workbench.plants import (
    AsymmetricCylinder,
    Fluid,
    FourWayValve,
    MassLoad,
    SecondOrderValve,
    ValveControlledServo,
)


def build():
    servo = ValveControlledServo(
        valve=FourWayValve(rated_flow=0.002, rated_current=0.04, centre_leakage=5e-12,
                           dynamics=SecondOrderValve(natural_frequency=600.0, damping=0.6)),
        actuator=AsymmetricCylinder(piston_area=0.003, area_ratio=0.6, stroke=0.8, line_volume_a=3e-4,
                                    line_volume_b=2e-4),
        load=MassLoad(mass=400.0, viscous_damping=1500.0, coulomb_friction=300.0),
        fluid=Fluid(bulk_modulus=1.2e9), supply_pressure=20e6)
    return servo, servo.operating_point(position=0.5, load_force=-5.0e3, velocity=0.05)


def main(repeats: int = 200) -> None:
    servo, point = build()
    scale = np.concatenate([servo.state_scale, servo.input_scale])

    def ode(t, x, u, params):
        return np.array([float(v) for v in servo.ode(list(x), list(u))])

    system = control.nlsys(ode, None, states=len(point.state), inputs=len(point.input))
    servo.jacobians(point)  # compile once, outside the timing
    exact = np.hstack(servo.jacobians(point)[:2])
    fd = control.linearize(system, point.state, point.input)
    errors = {
        "casadi exact": 0.0,
        "python-control FD": float(np.max(np.abs((np.hstack([fd.A, fd.B]) - exact) * scale))
                                   / np.max(np.abs(exact * scale))),
    }
    times = {
        "casadi exact": min(timeit.repeat(lambda: servo.jacobians(point), number=repeats, repeat=3)) / repeats,
        "python-control FD": min(timeit.repeat(lambda: control.linearize(system, point.state, point.input),
                                               number=repeats // 10, repeat=3)) / (repeats // 10),
    }
    for name in times:
        print(f"{name:20s} {times[name] * 1e6:10.1f} us per linearization, scaled max error {errors[name]:.2e}")
    print(f"ratio python-control / casadi: {times['python-control FD'] / times['casadi exact']:.1f}x")


if __name__ == "__main__":
    main()
