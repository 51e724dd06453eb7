"""Regenerates the key table of docs/scenarios.md from the validator's schema.

    .venv/bin/python scripts/update_scenario_docs.py
"""

from pathlib import Path

from flexjoint.scenario import schema_markdown

DOC = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"

text = DOC.read_text()
DOC.write_text(text[: text.index("| key |")] + schema_markdown() + "\n")
print(f"updated {DOC}")
