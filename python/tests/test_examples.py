# SPDX-License-Identifier: Apache-2.0
"""The example scripts run offline."""
import os
import subprocess
import sys

from conftest import SOURCE_DIR

EXAMPLES = SOURCE_DIR / "examples" / "python"


def _run(script, *args):
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True,
                          env=dict(os.environ), timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_safety_filter_example_runs_an_episode_with_the_offline_proposer():
    out = _run("safety_filter.py", "--episodes", "1", "--decisions", "2", "--view-size", "96")
    assert "decision 0:" in out and "NE " in out


def test_safety_filter_example_runs_with_a_python_model():
    out = _run("safety_filter.py", "--episodes", "1", "--decisions", "1", "--view-size", "96", "--model", "fake")
    assert "decision 0:" in out


def test_metrics_example_scores_episodes():
    out = _run("metrics.py", "--episodes", "1", "--view-size", "48", "--decisions", "1")
    assert "mean over 1 episodes" in out


def test_the_readmes_python_example_runs_and_repairs():
    text = (SOURCE_DIR / "README.md").read_text()
    block = text.split("## Python", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    done = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "repaired" in done.stdout or "unchanged" in done.stdout
