"""Linear controller elements of a servo loop: PID core, feed-forward, stabilising feedbacks, pre-filter.

Every element maps measured signals (SI: m, m/s, m/s², Pa) to a contribution to the valve
current (A) through a state-space model ``ẋ = A·x + B·s, u = C·x + D·s`` whose matrices are
built from the parameter values, so the same element serves a numeric simulation (floats) and
the tuner (CasADi symbols). Gains are per SI unit of the signal: a book gain in volts converts
by the amplifier, e.g. the position gain ``kp = Ksa·Kf`` (A/m), velocity feedback
``Ksa·Kfv`` (A·s/m), acceleration feedback ``Ksa·Kac`` (A·s²/m), pressure feedback
``Ksa·Kpf`` (A/Pa).

Signal names: ``reference`` (position command, m), ``position``, ``velocity``, ``pressure_a``, ``pressure_b``,
``acceleration``, ``load_pressure``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

from workbench.controllers.parameters import Parameterised
from workbench.errors import ParameterError
from workbench.plants.validation import require_in_range, require_non_negative, require_positive

SIGNALS = ("reference", "position", "velocity", "acceleration", "pressure_a", "pressure_b", "load_pressure")


@dataclass(frozen=True)
class StateSpaceMatrices:
    """Matrices of a linear element as nested lists (entries floats or CasADi symbols)."""

    a: list
    b: list
    c: list
    d: list


class LinearElement(Parameterised):
    """Base of the linear elements: ``signals`` in, one output, ``state_names`` internal states."""

    name: str
    signals: ClassVar[tuple[str, ...]]
    state_names: tuple[str, ...] = ()

    def matrices(self, values: Mapping[str, object]) -> StateSpaceMatrices:
        """The element's state-space matrices for parameter ``values`` (floats or symbols)."""
        raise NotImplementedError


@dataclass(frozen=True, kw_only=True)
class PID(LinearElement):
    """PID core on the position error, parallel form with set-point weights (Rydberg §9.3, eq. 9.3.4).

    ``u = kp·(b·r − y) + ki·∫(r − y)dt + kd·s/(1 + Tf·s)·(c·r − y)``

    With ``derivative_weight = 0`` (the default) the derivative acts on the feedback signal only,
    the book's form (§9.3.4). The integral is handled by :class:`ServoController` so that it can
    be clamped or back-calculated under saturation; this element holds the P and filtered D parts.
    ``Tf = Td/N`` in the textbook form ``Kd·s/(1 + s·Td/N)`` with ``Td = kd/kp``.

    Attributes
    ----------
    kp : float
        Proportional gain, A/m (``Ksa·Kf`` for the book's position loop).
    ki : float
        Integral gain, A/(m·s).
    kd : float
        Derivative gain, A·s/m.
    derivative_filter_time : float
        Tf in s; must be > 0 when ``kd`` ≠ 0 (otherwise the element is not proper).
    setpoint_weight, derivative_weight : float
        b and c in [0, 1].
    bounds : mapping
        Tuning bounds of ``kp``, ``ki``, ``kd``.
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    derivative_filter_time: float = 0.0
    setpoint_weight: float = 1.0
    derivative_weight: float = 0.0
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    name: str = "pid"

    signals: ClassVar[tuple[str, ...]] = ("reference", "position")
    parameter_units: ClassVar[dict[str, str]] = {"kp": "A/m", "ki": "A/(m*s)", "kd": "A*s/m"}

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("kp", "ki", "kd"):
            require_non_negative(owner, name, getattr(self, name), self.parameter_units[name])
        require_non_negative(owner, "derivative_filter_time", self.derivative_filter_time, "s")
        if self.has_derivative and self.derivative_filter_time == 0:
            raise ParameterError("derivative_filter_time", 0.0, "> 0 s when kd is tunable or non-zero "
                                 "(a pure derivative is not proper)", owner)
        require_in_range(owner, "setpoint_weight", self.setpoint_weight, 0.0, 1.0, "")
        require_in_range(owner, "derivative_weight", self.derivative_weight, 0.0, 1.0, "")
        self._check_bounds()

    @property
    def has_derivative(self) -> bool:
        return self.kd != 0 or "kd" in self.bounds

    @property
    def has_integral(self) -> bool:
        return self.ki != 0 or "ki" in self.bounds

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("derivative_filter",) if self.has_derivative else ()

    def matrices(self, values):
        kp, kd = values["kp"], values["kd"]
        b, c = self.setpoint_weight, self.derivative_weight
        if not self.has_derivative:
            return StateSpaceMatrices([], [], [], [[kp * b, -kp]])
        tf = self.derivative_filter_time
        return StateSpaceMatrices(
            a=[[-1.0 / tf]], b=[[c / tf, -1.0 / tf]], c=[[-kd / tf]],
            d=[[kp * b + kd * c / tf, -kp - kd / tf]])


@dataclass(frozen=True, kw_only=True)
class VelocityFeedForward(LinearElement):
    """Velocity feed-forward ``u = gain·s/(1 + s/ωf)·r`` (Rydberg §9.2).

    The book's ``Gff = s/Kv`` injected at the position-error summing point is
    ``gain = kp/Kv`` here (see :meth:`from_loop_gain`).

    Attributes
    ----------
    gain : float
        A·s/m.
    filter_bandwidth : float
        ωf in rad/s (book: 1000).
    """

    gain: float
    filter_bandwidth: float = 1000.0
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    name: str = "velocity_feedforward"

    signals: ClassVar[tuple[str, ...]] = ("reference",)
    state_names: ClassVar[tuple[str, ...]] = ("filter",)
    parameter_units: ClassVar[dict[str, str]] = {"gain": "A*s/m"}

    def __post_init__(self) -> None:
        require_non_negative(type(self).__name__, "gain", self.gain, "A*s/m")
        require_positive(type(self).__name__, "filter_bandwidth", self.filter_bandwidth, "rad/s")
        self._check_bounds()

    @classmethod
    def from_loop_gain(cls, kp: float, loop_gain: float, filter_bandwidth: float = 1000.0) -> VelocityFeedForward:
        """The book's ``Gff = s/Kv`` for a position gain ``kp`` (A/m) and loop gain ``Kv`` (1/s)."""
        require_positive(cls.__name__, "loop_gain", loop_gain, "1/s")
        return cls(gain=kp / loop_gain, filter_bandwidth=filter_bandwidth)

    def matrices(self, values):
        w = self.filter_bandwidth
        return StateSpaceMatrices([[-w]], [[w]], [[-values["gain"] * w]], [[values["gain"] * w]])


@dataclass(frozen=True, kw_only=True)
class AccelerationFeedForward(LinearElement):
    """Acceleration feed-forward ``u = gain·s²/(1 + s/ωf)²·r``.

    Attributes
    ----------
    gain : float
        A·s²/m.
    filter_bandwidth : float
        ωf in rad/s.
    """

    gain: float
    filter_bandwidth: float = 1000.0
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    name: str = "acceleration_feedforward"

    signals: ClassVar[tuple[str, ...]] = ("reference",)
    state_names: ClassVar[tuple[str, ...]] = ("filter_1", "filter_2")
    parameter_units: ClassVar[dict[str, str]] = {"gain": "A*s^2/m"}

    def __post_init__(self) -> None:
        require_non_negative(type(self).__name__, "gain", self.gain, "A*s^2/m")
        require_positive(type(self).__name__, "filter_bandwidth", self.filter_bandwidth, "rad/s")
        self._check_bounds()

    def matrices(self, values):
        w, k = self.filter_bandwidth, values["gain"]
        # z1' = w(r − z1); v = w(r − z1) = s/(1+s/w)·r; z2' = w(v − z2); u = k·w(v − z2)
        return StateSpaceMatrices(
            a=[[-w, 0.0], [-w * w, -w]], b=[[w], [w * w]], c=[[-k * w * w, -k * w]], d=[[k * w * w]])


@dataclass(frozen=True, kw_only=True)
class SignalFeedback(LinearElement):
    """Negative proportional feedback of one measured signal, ``u = −gain·signal``; use a subclass."""

    gain: float
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        require_non_negative(type(self).__name__, "gain", self.gain, self.parameter_units["gain"])
        self._check_bounds()

    def matrices(self, values):
        return StateSpaceMatrices([], [], [], [[-values["gain"]]])


@dataclass(frozen=True, kw_only=True)
class VelocityFeedback(SignalFeedback):
    """Negative velocity feedback ``u = −gain·v`` (Rydberg §7.4; ``gain = Ksa·Kfv``, A·s/m)."""

    name: str = "velocity_feedback"

    signals: ClassVar[tuple[str, ...]] = ("velocity",)
    parameter_units: ClassVar[dict[str, str]] = {"gain": "A*s/m"}


@dataclass(frozen=True, kw_only=True)
class AccelerationFeedback(SignalFeedback):
    """Negative acceleration feedback ``u = −gain·a`` (Rydberg §7.3, §7.9.1; ``gain = Ksa·Kac``, A·s²/m)."""

    name: str = "acceleration_feedback"

    signals: ClassVar[tuple[str, ...]] = ("acceleration",)
    parameter_units: ClassVar[dict[str, str]] = {"gain": "A*s^2/m"}


@dataclass(frozen=True, kw_only=True)
class PressureFeedback(LinearElement):
    """Negative load-pressure feedback, proportional or dynamic (high-pass), Rydberg §7.2.

    ``u = −gain·pL`` (proportional: raises Kce to ``Kce + gain·Kqi``, lowers static stiffness) or
    ``u = −gain·τs/(1 + τs)·pL`` (dynamic: the same damping near ωh when 1/τ ≪ ωh, no loss of
    static stiffness).

    Attributes
    ----------
    gain : float
        A/Pa (``Ksa·Kpf``).
    high_pass_time : float or None
        τ in s; ``None`` for proportional feedback.
    """

    gain: float
    high_pass_time: float | None = None
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    name: str = "pressure_feedback"

    signals: ClassVar[tuple[str, ...]] = ("load_pressure",)
    parameter_units: ClassVar[dict[str, str]] = {"gain": "A/Pa"}

    def __post_init__(self) -> None:
        require_non_negative(type(self).__name__, "gain", self.gain, "A/Pa")
        if self.high_pass_time is not None:
            require_positive(type(self).__name__, "high_pass_time", self.high_pass_time, "s")
        self._check_bounds()

    @property
    def state_names(self) -> tuple[str, ...]:
        return () if self.high_pass_time is None else ("high_pass",)

    def matrices(self, values):
        k = values["gain"]
        if self.high_pass_time is None:
            return StateSpaceMatrices([], [], [], [[-k]])
        tau = self.high_pass_time
        # x' = (pL − x)/τ ; u = −k·(pL − x) = −k·τs/(1 + τs)·pL
        return StateSpaceMatrices([[-1.0 / tau]], [[1.0 / tau]], [[k]], [[-k]])


@dataclass(frozen=True, kw_only=True)
class PreFilter(LinearElement):
    """Reference pre-filter ``ω²/(s² + 2ζωs + ω²)``; its output replaces the reference everywhere downstream.

    Attributes
    ----------
    bandwidth : float
        ω in rad/s.
    damping : float
        ζ (> 0).
    """

    bandwidth: float
    damping: float = 1.0
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    name: str = "prefilter"

    signals: ClassVar[tuple[str, ...]] = ("reference",)
    state_names: ClassVar[tuple[str, ...]] = ("position", "rate")
    parameter_units: ClassVar[dict[str, str]] = {"bandwidth": "rad/s"}

    def __post_init__(self) -> None:
        require_positive(type(self).__name__, "bandwidth", self.bandwidth, "rad/s")
        require_positive(type(self).__name__, "damping", self.damping, "")
        self._check_bounds()

    def matrices(self, values):
        w, z = values["bandwidth"], self.damping
        return StateSpaceMatrices([[0.0, 1.0], [-w * w, -2 * z * w]], [[0.0], [w * w]], [[1.0, 0.0]], [[0.0]])
