from pathlib import Path

import pytest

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
