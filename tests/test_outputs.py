"""What the package writes and draws: a CSV a block of rows at a time (the one-shot text, byte
for byte, without a copy of the log), files that appear whole or not at all, long signals drawn
as their envelope; the shipped scenarios found through the package; the symbolic extra named."""

from __future__ import annotations

import builtins
import importlib
import sys
import tracemalloc

import numpy as np
import pytest

import flexjoint
from flexjoint.csvfile import write_columns
from flexjoint.envelope import MAX_POINTS, envelope
from flexjoint.files import staged, write_text
from flexjoint.shipped import shipped_scenarios

from conftest import PAPER, ROOT


def columns(rows: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(1)
    cols = {f"c{i}": rng.standard_normal(rows) * 10.0 ** rng.integers(-12, 12, rows) for i in range(13)}
    special = [np.nan, np.inf, -0.0, 1e300]
    cols["c0"][:4] = special[:rows]
    return cols


def one_shot(path, cols, header):
    """The writer before streaming: the whole table stacked, then np.savetxt."""
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=header, comments="", fmt="%.10g")


@pytest.mark.parametrize("rows, block_rows", [(100, 7), (100, 100), (100, 1000), (1, 7)])
def test_the_csv_written_in_blocks_is_the_one_shot_text_byte_for_byte(tmp_path, rows, block_rows):
    cols = columns(rows)
    one_shot(tmp_path / "one.csv", cols, "a,b")
    write_columns(tmp_path / "blocks.csv", cols, "a,b", block_rows=block_rows)
    assert (tmp_path / "blocks.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()


def test_a_run_to_csv_is_unchanged(tmp_path):
    result = flexjoint.simulate(flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values({"sim.T": 0.5, "sim.metrics_from": 0.25}))
    header = ",".join(f"{n} [{flexjoint.result.UNITS[n]}]" for n in result.columns)
    one_shot(tmp_path / "one.csv", result.columns, header)
    assert result.to_csv(tmp_path / "run.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()


def test_writing_a_csv_needs_no_copy_of_the_log(tmp_path):
    cols = columns(50_000)
    log_bytes = sum(c.nbytes for c in cols.values())
    tracemalloc.start()
    try:
        write_columns(tmp_path / "x.csv", cols, "h", block_rows=1000)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 0.1 * log_bytes, f"peak {peak / 1e6:.2f} MB for a {log_bytes / 1e6:.1f} MB log"


def test_an_interrupted_csv_leaves_the_previous_file_and_nothing_else(tmp_path):
    (tmp_path / "x.csv").write_text("previous\n")

    def interrupt(done, total):
        if done > 10:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_columns(tmp_path / "x.csv", columns(100), "h", progress=interrupt, block_rows=7)
    assert [p.name for p in tmp_path.iterdir()] == ["x.csv"]
    assert (tmp_path / "x.csv").read_text() == "previous\n"


def test_staged_files_appear_together_or_not_at_all(tmp_path):
    out = tmp_path / "new" / "out"
    with pytest.raises(RuntimeError):
        with staged(out) as stage:
            (stage / "a.txt").write_text("a")
            raise RuntimeError("failed half-way")
    assert not out.exists()
    with staged(out) as stage:
        (stage / "a.txt").write_text("a")
        (stage / "sub").mkdir()
        (stage / "sub" / "b.txt").write_text("b")
        assert not (out / "a.txt").exists()
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == ["a.txt", "sub", "sub/b.txt"]
    assert write_text(out / "a.txt", "new").read_text() == "new"


def test_a_long_signal_is_drawn_as_the_band_of_its_buckets():
    n = 3 * MAX_POINTS + 1
    t = np.arange(n) * 1e-4
    chattering = np.where(np.arange(n) % 2 == 0, 1.0, -1.0) + 1e-3 * t  # switches every sample
    tt, yy = envelope(t, chattering)
    assert len(tt) == len(yy) <= MAX_POINTS + 2
    assert tt[0] == t[0] and tt[-1] == t[-1] and np.all(np.diff(tt) >= 0)
    assert yy.min() == chattering.min() and yy.max() == chattering.max()
    assert np.all(yy[0::2] < 0) and np.all(yy[1::2] > 0), "every bucket keeps the whole band"
    short = t[:MAX_POINTS], chattering[:MAX_POINTS]
    assert all(a is b for a, b in zip(envelope(*short), short)), "a short signal is drawn as it is"


def test_a_long_run_is_plotted_with_at_most_max_points_per_line(tmp_path):
    s = flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values({"sim.T": 25.0})  # 250,000 rows
    figure = flexjoint.simulate(s).plot(path=tmp_path / "p.png")
    lines = [line for ax in figure.axes for line in ax.get_lines()]
    assert len(lines) == 5 and all(len(line.get_xdata()) <= MAX_POINTS + 2 for line in lines)


def test_the_shipped_scenarios_are_found_through_the_package():
    for group in ("paper", "robustness"):
        shipped = sorted(p.name for p in shipped_scenarios(group).glob("*.toml"))
        assert shipped and shipped == sorted(p.name for p in (ROOT / "scenarios" / group).glob("*.toml"))


def test_symbolic_without_sympy_names_the_extra_to_install(monkeypatch):
    real_import = builtins.__import__

    def without_sympy(name, *args, **kwargs):
        if name == "sympy" or name.startswith("sympy."):
            raise ImportError("No module named 'sympy'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", without_sympy)
    monkeypatch.delitem(sys.modules, "flexjoint.symbolic", raising=False)
    with pytest.raises(ImportError, match=r"pip install 'flexjoint\[symbolic\]'"):
        importlib.import_module("flexjoint.symbolic")
