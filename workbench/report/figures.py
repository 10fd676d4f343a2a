"""Report figures: pure functions from a results ``series`` block to a :class:`matplotlib.figure.Figure`.

Figures are built on :class:`matplotlib.figure.Figure` directly (never ``pyplot``), so no global
figure registry is touched, and :func:`figure_svg` turns one into inline SVG markup for the HTML
report. Inputs follow the ``series`` part of the results schema (``schema.md``); numbers may be
the strings ``"inf"``, ``"-inf"``, ``"nan"`` as the results JSON writes them.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from workbench.report.formatting import format_value

#: rcParams for SVG output: glyphs as paths (no font needed by the reader) and content-hashed
#: element ids, so equal ids in two figures of one page always define equal elements
SVG_SETTINGS = {"svg.fonttype": "path", "svg.hashsalt": "workbench"}

#: where each series block keeps the array whose emptiness means "no data"
SERIES_KEYS = {"bode": "omega_rad_s", "nyquist": "real", "step": "time_s", "stiffness": "omega_rad_s",
               "sensitivity": "omega_rad_s", "pole_zero": "poles_real", "stroke": "position_m"}


def finite_or_none(value) -> float | None:
    """``value`` as a float, or ``None`` if it is missing, infinite or NaN.

    Examples
    --------
    >>> finite_or_none("6.0"), finite_or_none("inf"), finite_or_none(None)
    (6.0, None, None)
    """
    if value is None:
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def _filled(values) -> bool:
    """True if ``values`` (a list, an array or ``None``) holds anything: results straight from
    :func:`~workbench.run.run_design` carry numpy arrays, a loaded results.json lists."""
    return values is not None and len(values) > 0


def has_series(series: Mapping, name: str) -> bool:
    """True if ``series[name]`` is present and its data array is non-empty."""
    return _filled((series.get(name) or {}).get(SERIES_KEYS[name]))


def _array(values: Sequence) -> np.ndarray:
    return np.asarray([float(v) for v in values], dtype=float)


def _mark_margin(axes: Axes, frequency: float, bottom: float, top: float, text: str, color: str) -> None:
    """A vertical segment at ``frequency`` from ``bottom`` to ``top``, labelled on the side with more room."""
    axes.vlines(frequency, bottom, top, color=color, lw=1.4)
    low, high = axes.get_xlim()
    side = 1 if frequency * frequency < low * high else -1   # left of the log-axis middle: label to the right
    axes.annotate(text, (frequency, (bottom + top) / 2), xytext=(8 * side, 0), textcoords="offset points",
                  ha="left" if side > 0 else "right", va="center", color=color,
                  bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "edgecolor": "none", "alpha": 0.85})


#: figure margins in inches: room for the tick labels and the axis labels beside and below the axes
MARGINS = {"left": 0.95, "right": 0.2, "bottom": 0.6, "top": 0.2, "between": 0.35}


def _figure(width: float, height: float, rows: int = 1) -> Figure:
    """A figure with fixed margins (:data:`MARGINS`) for ``rows`` stacked axes sharing the x label: the layout
    needs no extra drawing pass, as matplotlib's constrained layout does (half the rendering time)."""
    figure = Figure(figsize=(width, height), layout="none")
    rows_height = height - MARGINS["bottom"] - MARGINS["top"]
    figure.subplots_adjust(left=MARGINS["left"] / width, right=1 - MARGINS["right"] / width,
                           bottom=MARGINS["bottom"] / height, top=1 - MARGINS["top"] / height,
                           hspace=MARGINS["between"] * rows / max(rows_height - MARGINS["between"] * (rows - 1), 1e-3))
    return figure


def _legend(axes: Axes) -> None:
    if axes.get_legend_handles_labels()[0]:
        axes.legend(loc="best", fontsize="small")


def bode_figure(bode: Mapping, scenario_bode: Sequence[Mapping] = ()) -> Figure:
    """Bode diagram of the open loop with its gain and phase margins marked.

    Parameters
    ----------
    bode : mapping
        ``omega_rad_s``, ``magnitude_db``, ``phase_deg`` arrays and the margins
        ``gain_margin_db``, ``gain_margin_frequency_rad_s``, ``phase_margin_deg``,
        ``phase_margin_frequency_rad_s`` (non-finite ones are not marked).
    scenario_bode : sequence of mapping
        Scenario loops to overlay, each with ``name`` and the same three arrays.

    Returns
    -------
    matplotlib.figure.Figure
        Magnitude (dB) above phase (deg), against ω (rad/s) on a log axis.
    """
    figure = _figure(7.5, 6.0, rows=2)
    magnitude, phase = figure.subplots(2, 1, sharex=True)
    for scenario in scenario_bode:
        omega = _array(scenario["omega_rad_s"])
        magnitude.semilogx(omega, _array(scenario["magnitude_db"]), lw=0.9, alpha=0.6,
                           label=str(scenario["name"]).replace("$", r"\$"))  # a name is text, never mathtext
        phase.semilogx(omega, _array(scenario["phase_deg"]), lw=0.9, alpha=0.6)
    omega = _array(bode["omega_rad_s"])
    shown = ", ".join(str(bode[key]) for key in ("scenario", "point") if bode.get(key)) or "design"
    magnitude.semilogx(omega, _array(bode["magnitude_db"]), color="black", lw=1.6,
                       label=shown.replace("$", r"\$").replace("_", " "))
    phase.semilogx(omega, _array(bode["phase_deg"]), color="black", lw=1.6)
    magnitude.axhline(0.0, color="grey", lw=0.8, ls=":")
    phase.axhline(-180.0, color="grey", lw=0.8, ls=":")

    margin, frequency = finite_or_none(bode["gain_margin_db"]), finite_or_none(bode["gain_margin_frequency_rad_s"])
    if margin is not None and frequency is not None:
        _mark_margin(magnitude, frequency, -margin, 0.0,
                     f"A_m = {format_value(margin)} dB at {format_value(frequency)} rad/s", "tab:red")
    margin, frequency = finite_or_none(bode["phase_margin_deg"]), finite_or_none(bode["phase_margin_frequency_rad_s"])
    if margin is not None and frequency is not None:
        _mark_margin(phase, frequency, -180.0, margin - 180.0,
                     f"φ_m = {format_value(margin)}° at {format_value(frequency)} rad/s", "tab:blue")

    magnitude.set_ylabel("magnitude |L(jω)| [dB]")
    phase.set_ylabel("phase ∠L(jω) [deg]")
    phase.set_xlabel("angular frequency ω [rad/s]")
    for axes in (magnitude, phase):
        axes.grid(True, which="both", lw=0.3)
    _legend(magnitude)
    return figure


def nyquist_figure(nyquist: Mapping, gain_margin_db) -> Figure:
    """Nyquist diagram of the open loop around the critical point.

    Parameters
    ----------
    nyquist : mapping
        ``real`` and ``imag`` arrays of L(jω) for ω ≥ 0 (the mirror image is drawn dashed).
    gain_margin_db : float or str
        A_m in dB; when finite, the crossing ``−10^(−A_m/20)`` of the negative real axis is
        marked and kept in view.

    Returns
    -------
    matplotlib.figure.Figure
        Equal axes spanning at least ±2 around the origin, with the unit circle and −1.
    """
    figure = _figure(6.0, 6.0)
    axes = figure.subplots()
    real, imag = _array(nyquist["real"]), _array(nyquist["imag"])
    axes.plot(real, imag, color="black", lw=1.4, label="L(jω), ω ≥ 0")
    axes.plot(real, -imag, color="black", lw=0.8, ls="--", alpha=0.5, label="ω ≤ 0")
    angle = np.linspace(0.0, 2.0 * math.pi, 361)
    axes.plot(np.cos(angle), np.sin(angle), color="grey", lw=0.8, ls=":", label="unit circle")
    axes.plot([-1.0], [0.0], marker="+", ms=14, mew=2, color="tab:red", ls="none", label="−1")
    view = 2.0
    margin = finite_or_none(gain_margin_db)
    if margin is not None:
        crossing = -(10.0 ** (-margin / 20.0))
        view = max(view, 1.2 * abs(crossing))
        axes.plot([crossing], [0.0], marker="o", color="tab:red", mfc="none", ls="none",
                  label=f"−1/A_m (A_m = {format_value(margin)} dB)")
    axes.set_xlim(-view, view)
    axes.set_ylim(-view, view)
    axes.set_aspect("equal")
    axes.axhline(0.0, color="grey", lw=0.5)
    axes.axvline(0.0, color="grey", lw=0.5)
    axes.set_xlabel("Re L(jω) [–]")
    axes.set_ylabel("Im L(jω) [–]")
    axes.grid(True, lw=0.3)
    _legend(axes)
    return figure


def _legend_above(axes: Axes, columns: int = 4) -> None:
    """The legend in a row above the axes, where it covers no curve."""
    if axes.get_legend_handles_labels()[0]:
        axes.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncols=columns, fontsize="small", frameon=False,
                    borderaxespad=0.2)


def step_figure(step: Mapping) -> Figure:
    """Step response: position (reference, linear and nonlinear, with the step requirements) and, when the nonlinear
    step was simulated, the valve current and both chamber pressures with their limits.

    Parameters
    ----------
    step : mapping
        ``time_s`` and ``reference_m``; ``linear_m`` and ``nonlinear_m`` when simulated (an empty
        array is not drawn); ``overshoot_limit`` (fraction of the step, or ``None``) and
        ``settling_band`` (fraction, or ``None``) measured from the final reference; optionally
        ``current_A``, ``pressure_a_Pa``, ``pressure_b_Pa`` with ``rated_current_A`` and
        ``supply_pressure_Pa``.

    Returns
    -------
    matplotlib.figure.Figure
        Position (mm) against time (s); below it current (mA) and pressures (bar) when given.

    Examples
    --------
    >>> figure = step_figure({"time_s": [0.0, 0.1, 0.2], "reference_m": [0.0, 0.01, 0.01],
    ...                       "linear_m": [0.0, 0.008, 0.0101], "nonlinear_m": [],
    ...                       "overshoot_limit": 0.05, "settling_band": 0.02})
    >>> [line.get_label() for line in figure.axes[0].lines]
    ['reference', 'linear', 'overshoot limit 5 %']
    """
    signals = _filled(step.get("current_A"))
    figure = _figure(7.5, 8.2 if signals else 4.7, rows=3 if signals else 1)
    figure.subplots_adjust(top=1 - 0.45 / figure.get_figheight())
    axes_list = np.atleast_1d(figure.subplots(3 if signals else 1, 1, sharex=True))
    axes = axes_list[0]
    # a servo's position in mm; an LTI plant's output in its own unit (the "_m" keys then hold that unit)
    scale, label = (1e3, "position x_p [mm]") if step.get("output_unit", "m") == "m" else (1.0, "output y [–]")
    time, reference = _array(step["time_s"]), scale * _array(step["reference_m"])
    axes.plot(time, reference, color="grey", lw=1.0, ls="--", label="reference")
    # the nonlinear step below, the linear one dashed on top: both stay visible where they agree
    for key, name, style in (("nonlinear_m", "nonlinear", {"color": "black", "lw": 1.6}),
                              ("linear_m", "linear", {"color": "tab:blue", "lw": 1.2, "ls": (0, (4, 2))})):
        if _filled(step.get(key)):
            axes.plot(time, scale * _array(step[key]), label=name, **style)
    final, size = reference[-1], reference[-1] - reference[0]
    overshoot = finite_or_none(step.get("overshoot_limit"))
    if overshoot is not None:
        axes.axhline(final + overshoot * size, color="tab:red", lw=1.0, ls=":",
                     label=f"overshoot limit {format_value(100 * overshoot)} %")
    band = finite_or_none(step.get("settling_band"))
    if band is not None:
        axes.axhspan(final - band * abs(size), final + band * abs(size), color="tab:green", alpha=0.3, lw=0,
                     label=f"±{format_value(100 * band)} % settling band")
    axes.set_ylabel(label)
    _legend_above(axes, 5)
    if signals:
        _valve_and_pressures(axes_list[1], axes_list[2], time, step)
    for each in axes_list:
        each.grid(True, lw=0.3)
    axes_list[-1].set_xlabel("time t [s]")
    return figure


def _limit_lines(axes: Axes, data: Sequence[np.ndarray], limits: Sequence[tuple[float, str, str, str]]) -> None:
    """Draw ``(value, label, color, style)`` limit lines; the axis follows the signals, and takes in a limit only
    when that stretches it by at most three times the signals' own range (a farther limit is named in the legend as
    off scale, so a small signal stays readable)."""
    values = np.concatenate([np.asarray(d, dtype=float) for d in data])
    low, high = float(np.nanmin(values)), float(np.nanmax(values))
    span = max(high - low, 1e-6 * max(abs(low), abs(high), 1e-12))
    bottom, top = low - 0.15 * span, high + 0.15 * span
    for value, label, color, style in limits:  # a limit without a label mirrors the one before it
        if bottom - 3 * span <= value <= top + 3 * span:
            bottom, top = min(bottom, value - 0.05 * span), max(top, value + 0.05 * span)
            axes.axhline(value, color=color, lw=1.0, ls=style, label=label or "_nolegend_")
        elif label:
            axes.plot([], [], color=color, lw=1.0, ls=style, label=f"{label} (off scale)")
    axes.set_ylim(bottom, top)


def _valve_and_pressures(current_axes: Axes, pressure_axes: Axes, time: np.ndarray, step: Mapping) -> None:
    """The valve current against its rated limits, and the chamber pressures against 0 (cavitation) and supply."""
    current = 1e3 * _array(step["current_A"])
    current_axes.plot(time, current, color="black", lw=1.3, label="valve current")
    rated = finite_or_none(step.get("rated_current_A"))
    limits = [] if rated is None else [(1e3 * rated, f"rated ±{format_value(1e3 * rated)} mA", "tab:red", "--"),
                                       (-1e3 * rated, "", "tab:red", "--")]
    _limit_lines(current_axes, [current], limits)
    current_axes.set_ylabel("current i [mA]")
    _legend_above(current_axes)
    chambers = [1e-5 * _array(step["pressure_a_Pa"]), 1e-5 * _array(step["pressure_b_Pa"])]
    pressure_axes.plot(time, chambers[0], color="tab:blue", lw=1.3, label="chamber A")
    pressure_axes.plot(time, chambers[1], color="tab:orange", lw=1.3, label="chamber B")
    supply = finite_or_none(step.get("supply_pressure_Pa"))
    limits = [(0.0, "cavitation (0 bar)", "tab:purple", ":")]
    if supply is not None:
        limits.insert(0, (1e-5 * supply, f"supply {format_value(1e-5 * supply)} bar", "tab:red", "--"))
    _limit_lines(pressure_axes, chambers, limits)
    pressure_axes.set_ylabel("pressure [bar]")
    _legend_above(pressure_axes)


def sensitivity_figure(sensitivity: Mapping) -> Figure:
    """|S| and |T| (dB) of the position loop with the peak Ms and the −3 dB bandwidth of T marked.

    Parameters
    ----------
    sensitivity : mapping
        ``omega_rad_s``, ``sensitivity_db``, ``complementary_db``, ``peak_db``, ``peak_frequency_rad_s`` and
        ``bandwidth_rad_s`` (non-finite ones are not marked).

    Examples
    --------
    >>> figure = sensitivity_figure({"omega_rad_s": [1.0, 10.0, 100.0], "sensitivity_db": [-20.0, 3.0, 0.0],
    ...     "complementary_db": [0.0, -1.0, -20.0], "peak_db": 3.0, "peak_frequency_rad_s": 10.0,
    ...     "bandwidth_rad_s": 20.0})
    >>> [line.get_label() for line in figure.axes[0].lines][:2]
    ['|S|', '|T|']
    """
    figure = _figure(7.5, 4.7)
    figure.subplots_adjust(top=1 - 0.45 / figure.get_figheight())
    axes = figure.subplots()
    omega = _array(sensitivity["omega_rad_s"])
    axes.semilogx(omega, _array(sensitivity["sensitivity_db"]), color="black", lw=1.5, label="|S|")
    axes.semilogx(omega, _array(sensitivity["complementary_db"]), color="tab:blue", lw=1.5, label="|T|")
    axes.axhline(-3.0, color="grey", lw=0.8, ls=":")
    peak, where = finite_or_none(sensitivity.get("peak_db")), finite_or_none(sensitivity.get("peak_frequency_rad_s"))
    if peak is not None and where is not None:
        axes.plot([where], [peak], "v", color="tab:red", label=f"Ms = {format_value(10 ** (peak / 20))} "
                                                                f"({format_value(peak)} dB) at {format_value(where)} rad/s")
    bandwidth = finite_or_none(sensitivity.get("bandwidth_rad_s"))
    if bandwidth is not None:
        axes.axvline(bandwidth, color="tab:green", lw=1.0, ls="--",
                     label=f"bandwidth {format_value(bandwidth)} rad/s (|T| = −3 dB)")
    bottom = max(min(np.nanmin(_array(sensitivity["sensitivity_db"])), -40.0), -80.0)
    axes.set_ylim(bottom, max(peak if peak is not None else 0.0, 0.0) + 6.0)
    axes.set_xlabel("angular frequency ω [rad/s]")
    axes.set_ylabel("magnitude [dB]")
    axes.grid(True, which="both", lw=0.3)
    _legend_above(axes, 2)
    return figure


#: closed-loop magnitude contours of the Nichols chart, dB
NICHOLS_CONTOURS = (-12.0, -6.0, -3.0, -1.0, 0.5, 1.0, 3.0, 6.0)


def nichols_figure(bode: Mapping) -> Figure:
    """Nichols chart of the loop (gain in dB against phase in degrees) over the closed-loop magnitude contours
    :data:`NICHOLS_CONTOURS`, with the critical point and the margins marked.

    Examples
    --------
    >>> figure = nichols_figure({"magnitude_db": [20.0, 0.0, -10.0], "phase_deg": [-100.0, -130.0, -180.0],
    ...     "gain_margin_db": 10.0, "phase_margin_deg": 50.0})
    >>> figure.axes[0].get_xlabel()
    'open-loop phase ∠L [deg]'
    """
    figure = _figure(7.5, 5.5)
    axes = figure.subplots()
    phase, magnitude = _array(bode["phase_deg"]), _array(bode["magnitude_db"])
    # the curve's phase shifted by whole turns so that its −180° crossing sits at −180°
    turns = np.round((np.interp(0.0, magnitude[::-1], phase[::-1]) + 180.0) / 360.0) if magnitude.size > 1 else 0.0
    phase = phase - 360.0 * turns
    low, high = min(phase.min(), -270.0), max(phase.max(), -90.0)
    bottom, top = max(magnitude.min(), -40.0), min(max(magnitude.max(), 20.0), 60.0)
    grid_phase, grid_gain = np.meshgrid(np.linspace(low, high, 241), np.linspace(bottom, top, 161))
    loop = 10 ** (grid_gain / 20) * np.exp(1j * np.radians(grid_phase))
    with np.errstate(divide="ignore", invalid="ignore"):
        closed = 20 * np.log10(np.abs(loop / (1 + loop)))
    contours = axes.contour(grid_phase, grid_gain, closed, levels=NICHOLS_CONTOURS, colors="grey", linewidths=0.6)
    axes.clabel(contours, fmt=lambda level: f"{level:g} dB", fontsize="x-small")
    axes.plot(phase, magnitude, color="black", lw=1.6, label="L(jω)")
    axes.plot([-180.0], [0.0], "+", color="tab:red", markersize=12, mew=2, label="critical point")
    margin = finite_or_none(bode.get("gain_margin_db"))
    if margin is not None and bottom <= -margin <= top:
        axes.vlines(-180.0, -margin, 0.0, color="tab:red", lw=1.4, label=f"A_m = {format_value(margin)} dB")
    phase_margin = finite_or_none(bode.get("phase_margin_deg"))
    if phase_margin is not None:
        axes.hlines(0.0, -180.0, -180.0 + phase_margin, color="tab:blue", lw=1.4,
                    label=f"φ_m = {format_value(phase_margin)}°")
    axes.set_xlim(low, high)
    axes.set_ylim(bottom, top)
    axes.set_xlabel("open-loop phase ∠L [deg]")
    axes.set_ylabel("open-loop gain |L| [dB]")
    axes.grid(True, lw=0.3)
    _legend(axes)
    return figure


def stroke_figure(stroke: Mapping) -> Figure:
    """ωh = √(K_h/M_t) over the stroke with its minimum and the design's operating positions marked.

    Examples
    --------
    >>> figure = stroke_figure({"position_m": [0.1, 0.5, 0.9], "omega_h_rad_s": [150.0, 94.3, 150.0],
    ...     "minimum_position_m": 0.5, "minimum_rad_s": 94.3, "positions_m": [0.5], "position_unit": "m"})
    >>> figure.axes[0].get_ylabel()
    'ω_h [rad/s]'
    """
    figure = _figure(7.5, 4.2)
    axes = figure.subplots()
    metres = stroke.get("position_unit", "m") == "m"
    scale, unit = (1e3, "mm") if metres else (1.0, stroke.get("position_unit", ""))
    position, omega = scale * _array(stroke["position_m"]), _array(stroke["omega_h_rad_s"])
    axes.plot(position, omega, color="black", lw=1.5, label="√(K_h/M_t)")
    lowest, where = finite_or_none(stroke.get("minimum_rad_s")), finite_or_none(stroke.get("minimum_position_m"))
    if lowest is not None and where is not None:
        axes.plot([scale * where], [lowest], "v", color="tab:red", markersize=8,
                  label=f"minimum {format_value(lowest)} rad/s ({format_value(lowest / (2 * math.pi))} Hz) "
                        f"at {format_value(scale * where)} {unit}")
    for k, x in enumerate(stroke.get("positions_m") or ()):
        axes.axvline(scale * float(x), color="tab:blue", lw=0.9, ls="--", label="design positions" if k == 0 else None)
    axes.set_xlabel(f"position x_p [{unit}]")
    axes.set_ylabel("ω_h [rad/s]")
    axes.grid(True, lw=0.3)
    _legend(axes)
    return figure


#: damping ratios drawn as rays in the pole-zero map
DAMPING_LINES = (0.1, 0.2, 0.4, 0.7)


def pole_zero_figure(pole_zero: Mapping) -> Figure:
    """Closed-loop poles (×) and the zeros of reference → position (○) in the s-plane, with lines of constant
    damping :data:`DAMPING_LINES`; a second panel zooms on the slower half of the poles when the fastest lie more
    than 30 times farther out than their median.

    Examples
    --------
    >>> figure = pole_zero_figure({"poles_real": [-1.0, -1.0, -5000.0], "poles_imag": [3.0, -3.0, 0.0],
    ...     "zeros_real": [], "zeros_imag": [], "sampled": False})
    >>> len(figure.axes)
    2
    """
    poles = _array(pole_zero["poles_real"]) + 1j * _array(pole_zero["poles_imag"])
    zeros = _array(pole_zero["zeros_real"]) + 1j * _array(pole_zero["zeros_imag"])
    magnitudes = np.sort(np.abs(poles[np.abs(poles) > 0]))
    median = magnitudes[(magnitudes.size - 1) // 2] if magnitudes.size else 0.0
    zoom = magnitudes.size > 2 and magnitudes[-1] > 30 * median
    figure = _figure(7.5, 4.7)
    panels = np.atleast_1d(figure.subplots(1, 2 if zoom else 1))
    if zoom:
        figure.subplots_adjust(wspace=0.35)
    reaches = [np.abs(np.concatenate([poles, zeros])).max() if poles.size else 1.0]
    if zoom:
        reaches.append(magnitudes[magnitudes <= 3 * median].max() * 1.5)
    for axes, reach in zip(panels, reaches):
        reach = max(reach, 1e-6) * 1.1
        for zeta in DAMPING_LINES:
            angle = math.acos(zeta)
            axes.plot([0, -reach * zeta], [0, reach * math.sin(angle)], color="grey", lw=0.6, ls=":")
            axes.plot([0, -reach * zeta], [0, -reach * math.sin(angle)], color="grey", lw=0.6, ls=":")
            axes.annotate(f"ζ = {zeta:g}", (-reach * zeta, reach * math.sin(angle)), fontsize="x-small",
                          color="grey", ha="right", va="top")
        axes.plot(poles.real, poles.imag, "x", color="tab:red", markersize=8, mew=1.6, label="closed-loop poles")
        if zeros.size:
            axes.plot(zeros.real, zeros.imag, "o", mfc="none", color="tab:blue", markersize=8, mew=1.4,
                      label="zeros of x_p/x_ref")
        axes.axhline(0.0, color="grey", lw=0.5)
        axes.axvline(0.0, color="grey", lw=0.5)
        axes.set_xlim(-reach, 0.15 * reach)
        axes.set_ylim(-reach, reach)
        axes.set_xlabel("Re s [1/s]")
        axes.grid(True, lw=0.3)
    panels[0].set_ylabel("Im s [rad/s]")
    if zoom:
        panels[1].set_title("slowest poles", fontsize="small")
    _legend(panels[0])
    return figure


def stiffness_figure(stiffness: Mapping) -> Figure:
    """Dynamic stiffness |ΔF_L/Δx_p| of the closed loop with the stiffness requirement.

    Parameters
    ----------
    stiffness : mapping
        ``omega_rad_s`` and ``stiffness_N_per_m`` arrays; ``requirement_N_per_m`` (or ``None``).

    Returns
    -------
    matplotlib.figure.Figure
        Stiffness (N/m) against ω (rad/s), log-log.
    """
    figure = _figure(7.5, 4.5)
    axes = figure.subplots()
    axes.loglog(_array(stiffness["omega_rad_s"]), _array(stiffness["stiffness_N_per_m"]), color="black", lw=1.4,
                label="closed loop")
    requirement = finite_or_none(stiffness.get("requirement_N_per_m"))
    if requirement is not None:
        axes.axhline(requirement, color="tab:red", lw=1.0, ls="--",
                     label=f"requirement {format_value(requirement)} N/m")
    axes.set_xlabel("angular frequency ω [rad/s]")
    axes.set_ylabel("dynamic stiffness [N/m]")
    axes.grid(True, which="both", lw=0.3)
    _legend(axes)
    return figure


@dataclass(frozen=True)
class Curve:
    """One line of a :class:`Panel`: ``y`` against ``x``, with its legend label and matplotlib line style."""

    label: str
    x: Sequence[float]
    y: Sequence[float]
    style: str = "-"


@dataclass(frozen=True)
class Panel:
    """One axes of :func:`panels_figure`: its curves, y label and scale."""

    ylabel: str
    curves: Sequence[Curve]
    log_y: bool = False


def panels_figure(panels: Sequence[Panel], xlabel: str, log_x: bool = False) -> Figure:
    """Panels stacked over a shared x axis, one legend each (the example reports' figures).

    Examples
    --------
    >>> figure = panels_figure([Panel("y [m]", [Curve("ramp", [0, 1], [0, 2])])], "time [s]")
    >>> len(figure.axes)
    1
    """
    figure = _figure(7.5, 2.2 + 2.3 * len(panels), rows=len(panels))
    axes_list = np.atleast_1d(figure.subplots(len(panels), 1, sharex=True))
    for axes, panel in zip(axes_list, panels):
        for curve in panel.curves:
            axes.plot(_array(curve.x), _array(curve.y), curve.style, lw=1.3, label=curve.label.replace("$", r"\$"))
        if log_x:
            axes.set_xscale("log")
        if panel.log_y:
            axes.set_yscale("log")
        axes.set_ylabel(panel.ylabel)
        axes.grid(True, which="both", lw=0.3)
        _legend(axes)
    axes_list[-1].set_xlabel(xlabel)
    return figure


def frequency_response_figure(responses: Sequence[tuple[str, Sequence[float], Sequence[complex]]],
                              magnitude_label: str = "magnitude [dB]") -> Figure:
    """Bode magnitude (dB) and unwrapped phase (deg) of several responses ``(label, ω [rad/s], G(jω))``."""
    magnitude, phase = [], []
    for label, omega, values in responses:
        values = np.asarray(values, dtype=complex)
        magnitude.append(Curve(label, omega, 20 * np.log10(np.abs(values))))
        phase.append(Curve(label, omega, np.degrees(np.unwrap(np.angle(values)))))
    return panels_figure([Panel(magnitude_label, magnitude), Panel("phase [deg]", phase)],
                         "angular frequency ω [rad/s]", log_x=True)


def _loop_shown(bode: Mapping) -> str:
    """Where the plotted loop is broken and in which scenario, e.g. "broken at position_feedback, x = 0.5 m"."""
    point = bode.get("point", "valve_input")
    return f"broken at {point}" + (f", {bode['scenario']}" if bode.get("scenario") else "")


def report_figures(results: Mapping) -> list[tuple[str, Figure]]:
    """The figures a report shows, as ``(caption, figure)``; a missing or empty series is left out.

    Parameters
    ----------
    results : mapping
        A results dictionary (``schema.md``); reads ``series`` and the certified
        ``loop["gain_margin_db"]`` for the Nyquist diagram.
    """
    series = results["series"]
    figures = []
    if has_series(series, "bode"):
        scenarios = series.get("scenario_bode") or ()
        where = _loop_shown(series["bode"])
        caption = f"Bode diagram of the loop {where}" + (" with the scenario loops overlaid" if scenarios else "")
        figures.append((caption, bode_figure(series["bode"], scenarios)))
    if has_series(series, "nyquist"):
        figures.append((f"Nyquist diagram of the loop {_loop_shown(series.get('bode', {}))}",
                        nyquist_figure(series["nyquist"], series.get("bode", results["loop"])["gain_margin_db"])))
    if has_series(series, "bode"):
        figures.append((f"Nichols chart of the loop {_loop_shown(series['bode'])}, with closed-loop magnitude "
                        "contours", nichols_figure(series["bode"])))
    if has_series(series, "sensitivity"):
        figures.append(("Sensitivity |S| and complementary sensitivity |T| of the position loop (inner feedbacks "
                        "closed)", sensitivity_figure(series["sensitivity"])))
    if has_series(series, "pole_zero"):
        sampled = " (sampled loop: s = ln z / Ts)" if series["pole_zero"].get("sampled") else ""
        figures.append((f"Closed-loop poles and zeros{sampled}", pole_zero_figure(series["pole_zero"])))
    if has_series(series, "step"):
        caption = "Step response" + (": position, valve current and chamber pressures"
                                     if _filled(series["step"].get("current_A")) else "")
        figures.append((caption, step_figure(series["step"])))
    if has_series(series, "stiffness"):
        figures.append(("Dynamic stiffness", stiffness_figure(series["stiffness"])))
    if has_series(series, "stroke"):
        figures.append(("Hydraulic resonance ω_h over the stroke, its minimum and the design positions",
                        stroke_figure(series["stroke"])))
    return figures


def comparison_figures(results: Mapping) -> list[tuple[str, Figure]]:
    """Position error and valve current of every compared controller, one figure per case on the nominal plant
    (the model-error cases are in the table only; none without a ``comparison`` block)."""
    block = results.get("comparison")
    if not block:
        return []
    figures = []
    for case in (c for c in block["cases"] if not c["model_errors"]):
        series = block["series"][case["name"]]
        time = series["time_s"]
        errors = [Curve(name, time, data["error_mm"]) for name, data in series["controllers"].items()]
        currents = [Curve(name, time, data["current_mA"]) for name, data in series["controllers"].items()]
        figure = panels_figure([Panel("position error [mm]", errors), Panel("valve current [mA]", currents)],
                               "time [s]")
        figures.append((f"{case['name']}: {case['description']}", figure))
    return figures


def figure_svg(figure: Figure) -> str:
    """Inline SVG markup of ``figure``, without XML prolog, doctype or metadata, for an HTML page.

    Text is drawn as paths and the output references nothing outside itself (its ``href`` s
    point at its own ``#ids``), so the page needs no fonts or files.

    Examples
    --------
    >>> figure_svg(Figure(figsize=(1, 1)))[:4]
    '<svg'
    """
    buffer = io.StringIO()
    with matplotlib.rc_context(SVG_SETTINGS):
        figure.savefig(buffer, format="svg", metadata={"Date": None, "Creator": None, "Format": None, "Type": None})
    text = buffer.getvalue()
    return text[text.index("<svg"):]
