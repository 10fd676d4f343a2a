"""Requirements with certified verdicts (``normalized`` ≤ 1 means met) and optional tuner proxies."""

from workbench.specs.base import Evidence, Proxy, Spec, Verdict
from workbench.specs.frequency import (
    BandwidthSpec,
    DampingSpec,
    DiskMarginSpec,
    DynamicComplianceSpec,
    GainMarginSpec,
    MaximumBandwidthSpec,
    PhaseMarginSpec,
    SensitivityPeakSpec,
    StaticStiffnessSpec,
    VelocityErrorSpec,
)
from workbench.specs.time import (
    CavitationSpec,
    OvershootSpec,
    PeakCurrentSpec,
    RiseTimeSpec,
    SettlingTimeSpec,
    SteadyStateErrorSpec,
)

#: every spec kind by its name (design files use these names)
SPECS = {cls.kind: cls for cls in (
    GainMarginSpec, PhaseMarginSpec, SensitivityPeakSpec, DiskMarginSpec, BandwidthSpec, MaximumBandwidthSpec,
    StaticStiffnessSpec, DynamicComplianceSpec, DampingSpec, VelocityErrorSpec, OvershootSpec, RiseTimeSpec,
    SettlingTimeSpec, SteadyStateErrorSpec, PeakCurrentSpec, CavitationSpec,
)}

__all__ = [
    "SPECS", "BandwidthSpec", "CavitationSpec", "DampingSpec", "DiskMarginSpec", "DynamicComplianceSpec", "Evidence",
    "GainMarginSpec", "MaximumBandwidthSpec", "OvershootSpec", "PeakCurrentSpec", "PhaseMarginSpec", "Proxy",
    "RiseTimeSpec", "SensitivityPeakSpec", "SettlingTimeSpec", "Spec", "StaticStiffnessSpec", "SteadyStateErrorSpec",
    "Verdict", "VelocityErrorSpec",
]
