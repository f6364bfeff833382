"""``make demo``'s script, run in a copy of the checkout, changes nothing git tracks.

The copy holds the working tree's tracked files, committed into a fresh repository, with the
venv and the colcon install linked in; the demo runs a 0.4 s version of its scenario (the arm
motion at 0.1 s) with small videos. It must write its bags, table, plots and videos under
runs/demo/ and leave ``git status`` as it was (README.md and docs/ are ``make results``').
"""

import os
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
FORMULATIONS = ("adaptive_gains", "velocity_damper", "viability")


def _git(cwd: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                          text=True).stdout


@pytest.fixture
def checkout_copy(tmp_path) -> Path:
    copy = tmp_path / "repo"
    files = [f for f in _git(ROOT, "ls-files", "-z").split("\0") if f]
    for name in files:
        src, dst = ROOT / name, copy / name
        if src.is_file():
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.write_bytes(src.read_bytes())
            dst.chmod(src.stat().st_mode)
    (copy / ".venv").symlink_to(ROOT / ".venv")
    (copy / "ros_ws" / "install").symlink_to(ROOT / "ros_ws" / "install")
    _git(copy, "init", "-q")
    _git(copy, "add", "-A")
    _git(copy, "-c", "user.name=t", "-c", "user.email=t@example.org", "commit", "-qm", "copy")
    return copy


@pytest.mark.slow
def test_demo_writes_only_under_runs(checkout_copy, tmp_path):
    raw = yaml.safe_load((ROOT / "scenarios" / "iva_collision.yaml").read_text())
    raw["duration"] = 0.4
    raw["timeline"][0]["t"] = 0.1
    scenario = tmp_path / "iva_collision.yaml"
    scenario.write_text(yaml.safe_dump(raw))
    before = _git(checkout_copy, "status", "--porcelain", "--ignored=no")
    env = {**os.environ, "DEMO_SCENARIO": str(scenario), "DEMO_VIDEO_SIZE": "160x120"}
    env.pop("DEMO_OUT", None)
    done = subprocess.run(["bash", "scripts/demo.sh"], cwd=checkout_copy, env=env, check=False,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert _git(checkout_copy, "status", "--porcelain", "--ignored=no") == before
    out = checkout_copy / "runs" / "demo"
    assert (out / "results.md").is_file() and (out / "metrics.json").is_file()
    videos = sorted(p.name for p in out.glob("*") if p.suffix in (".mp4", ".gif"))
    suffix = videos[0].rsplit(".", 1)[1] if videos else "?"
    assert videos == sorted([f"iva_collision_{f}.{suffix}" for f in FORMULATIONS]
                            + [f"side_by_side.{suffix}"])
