import copy
from pathlib import Path

import pytest

from flexjoint.chain import ChainScenario

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper"


@pytest.fixture
def paper_dir() -> Path:
    return PAPER


@pytest.fixture
def write_toml(tmp_path):
    """Writes a scenario file from text; returns its path."""

    def write(text: str, name: str = "s.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


def one_joint_chain(one_link) -> ChainScenario:
    """The paper's one-link scenario as a chain of one joint: a link hanging along -z, turning
    about -y, so that g(q) = mgl sin q, with M = izz + m l^2 (T-eq. 62 for n = 1)."""
    raw = copy.deepcopy(one_link.to_toml_dict())
    plant = one_link.data["plant"]
    for table in ("plant", "model", "mismatch"):
        raw.pop(table, None)
    mass = 100.0
    length = plant["mgl"] / (mass * 9.81)
    izz = plant["M"] - mass * length**2
    raw["robot"] = {"gravity": [0.0, 0.0, -9.81]}
    raw["joints"] = [{"axis": [0.0, -1.0, 0.0], "mass": mass, "com": [0.0, 0.0, -length],
                      "inertia": [izz, izz, izz, 0.0, 0.0, 0.0], "K": plant["K"], "D": plant["D"], "B": plant["B"]}]
    return ChainScenario.from_dict(raw)
