import subprocess
import sys

from sos_sim import __version__
from sos_sim.cli import main


def test_version_flag(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.strip() == f"sos-sim {__version__}"


def test_console_script_runs_as_module():
    out = subprocess.run([sys.executable, "-m", "sos_sim.cli", "--version"], capture_output=True, text=True)
    assert out.returncode == 0
    assert __version__ in out.stdout
