"""docs/python.md's example, run as written (taken from the page itself)."""
import os
import re
import subprocess

from conftest import ROOT, py_env


def readme_example():
    text = open(os.path.join(ROOT, "docs", "python.md")).read()
    return re.search(r"```python\n(.*?)```", text, re.S).group(1)


def test_the_readme_example_runs_as_written(fbd):
    code = readme_example()
    assert len(code.strip().splitlines()) <= 12
    env = py_env()
    env["FB_BLACKBOARD"] = fbd.name
    r = subprocess.run(["/usr/bin/python3", "-c", code], env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [
        "0.5 python", "[0.75]",
        f"not_found 2 no variable 'Demo/nothing' on blackboard '{fbd.name}'"]
