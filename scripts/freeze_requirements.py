"""Write requirements/lock.txt: the venv's distributions pinned with ==, as pip installs them.

The ROS wheels carry their Python packages' own ``*.egg-info`` folders (rclpy, action_msgs, ...);
those are not PyPI distributions, so they are left out. Regenerate after changing
requirements/direct.txt:  python3.11 -m venv /tmp/v && /tmp/v/bin/pip install -r
requirements/direct.txt && /tmp/v/bin/python scripts/freeze_requirements.py
"""

import sys
from importlib import metadata
from pathlib import Path

LOCK = Path(__file__).resolve().parents[1] / "requirements" / "lock.txt"


def main() -> int:
    """Write the lock file from the running interpreter's environment."""
    pins = {}
    for dist in metadata.distributions():
        if str(dist._path).endswith(".egg-info"):  # embedded in a ROS wheel, not on PyPI
            continue
        name = dist.metadata["Name"]
        if name in ("pip", "setuptools", "wheel"):
            continue
        pins[name.lower()] = f"{name}=={dist.version}"
    header = (
        "# Every distribution of the venv, pinned (scripts/freeze_requirements.py from "
        "requirements/direct.txt).\n# scripts/setup.sh installs this file with --no-deps.\n"
    )
    LOCK.write_text(header + "\n".join(pins[k] for k in sorted(pins)) + "\n")
    print(f"wrote {len(pins)} pins to {LOCK}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
