"""workbench: controller design for electro-hydraulic servo systems."""

__version__ = "0.1.0"
