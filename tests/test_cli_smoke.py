import subprocess
import sys

from dqhybrid.cli.main import main


def test_help_and_demo(capsys):
    assert main([]) == 0
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "translation (ref) = [1. 2. 3.]" in out


def test_unknown_command_exits_2():
    proc = subprocess.run([sys.executable, "-m", "dqhybrid", "bogus"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "invalid choice" in proc.stderr
    assert "Traceback" not in proc.stderr
