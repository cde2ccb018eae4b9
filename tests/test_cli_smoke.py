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


def test_reproduce_help_lists_every_registered_experiment_and_section():
    from dqhybrid.experiments import paper

    proc = subprocess.run([sys.executable, "-m", "dqhybrid", "reproduce", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    text = " ".join(proc.stdout.split())  # argparse wraps lines
    for name in paper.EXPERIMENTS:
        assert f" {name}," in text or f" {name};" in text or text.endswith(f" {name}") or f" {name} " in text, name
    for _key, (title, _) in paper.SECTIONS.items():
        assert title.removeprefix("Beyond the paper: ") in text, title
    assert {"torque_hold", "torque_chatter", "torque_flip", "torque_disturbance"} <= set(paper.EXPERIMENTS)


def test_the_claim_summary_cuts_statements_at_a_word():
    from dqhybrid.cli.cmd_reproduce import claim_line

    v = {"id": "C1a", "verdict": "supported", "statement": "Speed of convergence is unchanged by the hysteresis width"}
    line = claim_line(v, width=60)
    assert len(line) <= 60 and line.endswith(" …")
    words = v["statement"].split()
    kept = line.split("supported", 1)[1].strip().removesuffix("…").split()
    assert kept == words[: len(kept)]  # whole words only: no "Spe" or "w"
    assert claim_line(v, width=200).endswith("hysteresis width")
