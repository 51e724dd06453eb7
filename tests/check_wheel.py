"""The package as a user installs it (`make test-wheel`): run with the Python of a fresh virtual
environment into which only the wheel was installed, it checks from a folder outside the
checkout that the scenarios come with the package (`flexjoint reproduce` finds them), that the
version is the package's, and that flexjoint.symbolic names the extra it needs.

Not collected by pytest (no test_ prefix): it needs that environment.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import flexjoint

#: Runs per controller of the Monte Carlo part: enough to run the robustness scenarios, quick.
MC_RUNS = 20


def flexjoint_command(*args: str, cwd: Path) -> str:
    command = Path(sys.executable).parent / "flexjoint"
    done = subprocess.run([str(command), *args], cwd=cwd, capture_output=True, text=True)
    assert done.returncode == 0, f"flexjoint {' '.join(args)}: exit {done.returncode}\n{done.stderr}"
    return done.stdout


def check_imported_from_the_environment() -> None:
    where = Path(flexjoint.__file__).resolve()
    assert Path(sys.prefix).resolve() in where.parents, f"flexjoint imported from {where}, not from {sys.prefix}"


def check_reproduce(tmp: Path) -> None:
    out = tmp / "paper"
    flexjoint_command("reproduce", "--out", str(out), "--mc-runs", str(MC_RUNS), cwd=tmp)
    joints = [f"joints_{name}.png" for name in ("two_link", "seven_joint")]
    for name in ["REPORT.md", "metrics.json", "robustness.png"] + [f"fig{i}.png" for i in range(3, 9)] + joints:
        assert (out / name).is_file(), f"reproduce wrote no {name}"
    report = (out / "REPORT.md").read_text()
    assert "## Robustness" in report and "## Robots with n flexible joints" in report


def check_version(tmp: Path) -> None:
    assert flexjoint_command("--version", cwd=tmp).strip() == f"flexjoint {flexjoint.__version__}"


def check_symbolic_names_its_extra(tmp: Path) -> None:
    done = subprocess.run([sys.executable, "-c", "import flexjoint.symbolic"], cwd=tmp, capture_output=True, text=True)
    assert done.returncode != 0 and "pip install 'flexjoint[symbolic]'" in done.stderr, done.stderr


def main() -> None:
    check_imported_from_the_environment()
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        check_version(tmp)
        check_reproduce(tmp)
        check_symbolic_names_its_extra(tmp)
    print(f"the installed wheel works outside the checkout ({Path(flexjoint.__file__).parent})")


if __name__ == "__main__":
    main()
