"""The command line skeleton (the full CLI is its own issue)."""

import subprocess
import sys

from workbench.cli import main


def test_list_names_every_plant_model_with_parameters(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("FourWayValve", "SymmetricCylinder", "AsymmetricCylinder", "RotaryActuator", "MassLoad",
                 "ValveControlledServo"):
        assert name in out
    assert "rated_flow (required)" in out


def test_module_entry_point_runs():
    result = subprocess.run([sys.executable, "-m", "workbench", "--version"], capture_output=True, text=True)
    assert result.returncode == 0
    assert result.stdout.startswith("workbench ")
