"""Inputs that ask too much (huge, deep, wide presets and values; 10^9 seeds; 10^4 workers)
are refused in one line before any work, and a refused value is shown briefly."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from arnnedvsc_ros import limits, params
from arnnedvsc_ros.cli import main

CONFIG = Path(__file__).resolve().parents[1] / "config" / "dmr_circle.yaml"


def _one_line(capsys, argv: list[str]) -> str:
    code = main(argv)
    _out, err = capsys.readouterr()
    assert code == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert len(err) < 400, err  # the value is shown briefly, never whole
    return err


def _preset(tmp_path: Path, body: str) -> str:
    path = tmp_path / "p.yaml"
    path.write_text("/**:\n  ros__parameters:\n" + body)
    return str(path)


@pytest.mark.parametrize("depth", [limits.MAX_DEPTH + 1, 60_000])
def test_a_deep_set_value_is_one_line(capsys, tmp_path: Path, depth: int) -> None:
    value = "[" * depth + "]" * depth
    err = _one_line(capsys, ["sim", "--config", str(CONFIG), f"--set=arnn.eta={value}",
                             "--out", str(tmp_path / "o")])
    assert "arnn.eta" in err and ("nested more than 32" in err or "nesting depth" in err)


def test_limits_of_a_preset_are_one_line_each(capsys, tmp_path: Path) -> None:
    wide = "{" + ", ".join(f"k{i}: {i}" for i in range(limits.MAX_KEYS + 1)) + "}"
    long = "[" + ",".join("0" for _ in range(limits.MAX_ITEMS + 1)) + "]"
    # a "billion laughs" tree multiplies through aliases; a thousand of them is the bound
    laughs = "    a: &a [x, x, x, x, x, x, x, x, x, x]\n    b: [" + ", ".join(
        ["*a"] * (limits.MAX_ALIASES + 1)) + "]\n"
    cases = {
        "keys": ("    wide: " + wide + "\n", f"more than {limits.MAX_KEYS} keys"),
        "items": ("    arnn.eta: " + long + "\n", f"more than {limits.MAX_ITEMS} items"),
        "size": ("    x: '" + "y" * limits.MAX_YAML_BYTES + "'\n",
                 f"at most {limits.MAX_YAML_BYTES} bytes"),
        "aliases": (laughs, f"more than {limits.MAX_ALIASES} aliases"),
    }
    for name, (body, said) in cases.items():
        sub = tmp_path / name
        sub.mkdir()
        err = _one_line(capsys, ["sim", "--config", _preset(sub, body), "--out",
                                 str(sub / "o")])
        assert said in err and "--config" in err, (name, err)


def test_a_fifo_preset_is_not_opened(capsys, tmp_path: Path) -> None:
    fifo = tmp_path / "p.yaml"
    os.mkfifo(fifo)  # read_text() would block this test forever
    err = _one_line(capsys, ["sim", "--config", str(fifo), "--out", str(tmp_path / "o")])
    assert "not a regular file" in err


def test_a_sweep_asking_a_billion_seeds_or_runs_is_one_line(capsys, tmp_path: Path) -> None:
    spec = tmp_path / "s.yaml"
    spec.write_text("seeds: 1000000000\n")
    err = _one_line(capsys, ["sweep", str(spec), "--out", str(tmp_path / "o")])
    assert "sweep.seeds" in err and f"at most {limits.MAX_SEEDS}" in err
    grid = ", ".join(f"dvsc.c{i}: [{', '.join(str(k) for k in range(100))}]" for i in (1, 2))
    spec.write_text(f"seeds: 200\ngrid: {{{grid}}}\n")  # 10^4 sets x 200 seeds
    err = _one_line(capsys, ["sweep", str(spec), "--out", str(tmp_path / "o")])
    assert f"at most {limits.MAX_RUNS} per spec" in err


def test_workers_are_capped_to_the_machine(capsys, tmp_path: Path) -> None:
    from arnnedvsc_ros.sweep import execute, expand

    spec = tmp_path / "s.yaml"
    spec.write_text(f"base: {CONFIG}\nseeds: 3\nset: {{sim.duration: 0.05}}\n")
    from arnnedvsc_ros.sweep import load_spec

    tasks = [r.task() for r in expand(load_spec(spec))]
    summary = execute(tasks, tmp_path / "o", workers=10_000, progress=False)
    _out, err = capsys.readouterr()
    cores = limits.machine_cores()
    assert summary["workers"] == cores <= (os.cpu_count() or 1)
    assert f"--workers 10000 capped to {cores}" in err and len(err.strip().splitlines()) == 1
    assert limits.cap_workers(1) == 1 and limits.cap_workers(None) == cores


def test_a_refused_value_is_shown_briefly() -> None:
    huge = "x" * (1 << 20)
    text = limits.brief(huge)
    assert len(text) <= limits.SHOWN_CHARS + 10
    assert "str" in text and str(1 << 20) in text and text.count("x") >= 20
    assert limits.brief([1.0, 2.0]) == "[1.0, 2.0]"  # short values stay as they are
    with pytest.raises(params.ParameterError) as exc:
        params.validate({"arnn.eta": huge})
    assert len(str(exc.value)) < 200 and "arnn.eta" in str(exc.value)
