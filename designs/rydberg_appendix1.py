"""Rydberg, Appendix 1: design of a linear position servo — sizing, certified analysis, published vs computed.

Run ``python designs/rydberg_appendix1.py``. The sizing chain follows the book's slides; the
margins, bandwidth and stiffness are then measured on the exact linearization of the sized
nonlinear plant at mid-stroke (the book's worst case), not taken from the sizing formulas.
"""

from __future__ import annotations

from dataclasses import replace

from workbench.analysis import analyse_position_loop
from workbench.sizing import PositionServoRequirements, size_position_servo

REQUIREMENTS = PositionServoRequirements(
    max_load_force=28e3, moving_mass=900.0, max_velocity=0.75, supply_pressure=21e6, bulk_modulus=1.0e9,
    stroke=1.0, bandwidth=12.0, amplitude_margin_db=6.0, rated_valve_drop=70e5, rated_current=0.050,
    transducer_gain=10.0, stiffness_load_force=10e3, allowed_position_error=2.0e-3, threshold_error=0.5e-3,
)
#: the low-leakage valve of slide c3
IMPROVED_CENTRE_LEAKAGE = 0.6e-11

#: (symbol, published value, unit, tolerance, note) as printed in the book
PUBLISHED = [
    ("A_p", 0.002, "m^2", 0.01, ""),
    ("q_N", 0.0015, "m^3/s", 0.01, "90 L/min"),
    ("K_qiN", 0.03, "m^3/(s*A)", 0.01, ""),
    ("K_qi0", 0.052, "m^3/(s*A)", 0.01, "book rounds 0.03·√3 = 0.05196"),
    ("K_c0", 1.2e-11, "m^5/(N*s)", 0.01, "book takes K_v = δ_hω_h; exact 6 dB gives 1.197e-11"),
    ("q_c", 0.00025, "m^3/s", 0.01, "book rounds 2.52e-4"),
    ("omega_h,min", 94.3, "rad/s", 0.01, ""),
    ("delta_h,min", 0.127, "", 0.01, ""),
    ("K_sa", 0.046, "A/V", 0.01, "book rounds 0.0462"),
    ("S_c", 4.0e6, "N/m", 0.01, ""),
    ("S_c,req", 5.0e6, "N/m", 0.01, ""),
]
PUBLISHED_IMPROVED = [
    ("S_c", 8.0e6, "N/m", 0.01, "partly illegible in the source; reads 8·10⁶"),
    ("DeltaX_p,FL", 0.00125, "m", 0.01, ""),
    ("Delta_i_TH", 0.00023, "A", 0.01, "book rounds 0.000231"),
    ("DeltaX_p,tot", 0.00175, "m", 0.01, ""),
]


def comparison_rows(sizing, published):
    """Rows (symbol, published, computed, unit, relative error, ok, note)."""
    rows = []
    for symbol, value, unit, tolerance, note in published:
        computed = sizing[symbol]
        error = abs(computed - value) / abs(value)
        rows.append((symbol, value, computed, unit, error, error <= tolerance, note))
    return rows


def main() -> None:
    sizing = size_position_servo(REQUIREMENTS)
    improved = size_position_servo(replace(REQUIREMENTS, centre_leakage=IMPROVED_CENTRE_LEAKAGE))

    print("Rydberg Appendix 1 — sizing derivation")
    for step in sizing.steps:
        print(f"  {step.symbol:15s} = {step.value:11.4g} {step.unit:11s} {step.formula}"
              + (f"   [{step.note}]" if step.note else ""))

    servo = sizing.servo()
    point = servo.operating_point(position=REQUIREMENTS.stroke / 2)
    plant = servo.characteristics(point)
    loop = analyse_position_loop(servo, sizing.amplifier_gain, point)
    print("\nCertified analysis of the sized nonlinear plant, linearized at mid-stroke")
    print(f"  omega_h = {plant.omega_h:.4g} rad/s, delta_h = {plant.delta_h:.4g}, K_h = {plant.K_h:.4g} N/m")
    print(f"  K_v = {loop.K_v:.4g} 1/s, gain margin = {loop.gain_margin.value_db:.3f} dB at "
          f"{loop.gain_margin.frequency:.4g} rad/s, phase margin = {loop.phase_margin.value_deg:.2f} deg at "
          f"{loop.phase_margin.frequency:.4g} rad/s")
    print(f"  bandwidth = {loop.bandwidth:.4g} rad/s, static stiffness = {loop.static_stiffness:.4g} N/m "
          f"(required {sizing['S_c,req']:.3g}: {'met' if loop.static_stiffness >= sizing['S_c,req'] else 'NOT met'})")

    print("\nPublished vs computed")
    print(f"  {'quantity':15s} {'published':>11s} {'computed':>11s} {'rel.err':>8s}  ok")
    for label, rows in (("book design", comparison_rows(sizing, PUBLISHED)),
                        ("Kc0 = 0.6e-11", comparison_rows(improved, PUBLISHED_IMPROVED))):
        print(f"  -- {label}")
        for symbol, value, computed, unit, error, ok, note in rows:
            print(f"  {symbol:15s} {value:11.4g} {computed:11.4g} {error:8.2%}  {'yes' if ok else 'NO '}"
                  + (f"  {note}" if note else ""))


if __name__ == "__main__":
    main()
