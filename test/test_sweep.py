"""Sweeps: expansion and Monte-Carlo draws, resumability, parallel == serial, Dask == local."""

from __future__ import annotations

import textwrap

import pytest

from arnnedvsc_ros.sweep import execute, expand, load_results, load_spec, run_sweep

SPEC = textwrap.dedent("""\
    base: dmr_circle.yaml
    set: {sim.duration: 0.6, reference.ramp_time: 0.3}
    controllers: [arnnedvsc, dvsc, pi]
    scenarios:
      nominal: {}
      disturbance: {scenario.disturbance_start: {uniform: [0.1, 0.4]},
                    scenario.disturbance_length: 0.1}
    seeds: 2
    random: {reference.radius: {uniform: [2.5, 3.25]}}
    """)


@pytest.fixture()
def spec(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text(SPEC)
    # base is resolved against the spec's folder, then the cwd, then ../config
    (tmp_path / "dmr_circle.yaml").write_text(
        (__import__("pathlib").Path(__file__).parents[1] / "config" / "dmr_circle.yaml")
        .read_text())
    return path


def _metrics(out):
    return {k: (r["status"], r["metrics"]) for k, r in load_results(out).items()}


def test_expand_draws_per_seed_and_pairs_controllers(spec):
    runs = expand(load_spec(spec))
    assert len(runs) == 2 * 3 * 2 and len({r.key for r in runs}) == len(runs)
    by = {(r.scenario, r.controller, r.seed): r for r in runs}
    for seed in (0, 1):
        radii = {r.values["reference.radius"] for r in runs if r.seed == seed}
        assert len(radii) == 1  # the same draw for every controller and scenario
        assert 2.5 <= radii.pop() <= 3.25
    assert by[("nominal", "pi", 0)].values["reference.radius"] != \
        by[("nominal", "pi", 1)].values["reference.radius"]
    assert by[("disturbance", "dvsc", 1)].values["plant.scenario"] == "disturbance"
    assert by[("nominal", "dvsc", 1)].values["controller.type"] == "dvsc"
    assert by[("nominal", "dvsc", 1)].values["seed"] == 1
    assert expand(load_spec(spec))[3].key == runs[3].key  # deterministic


def test_resume_runs_nothing_new_and_serial_equals_parallel(spec, tmp_path):
    a, b = tmp_path / "serial", tmp_path / "parallel"
    tasks = [r.task() for r in expand(load_spec(spec))]
    first = execute(tasks[:5], a, workers=1, progress=False)
    assert first["ran"] == 5
    # a torn last line (a kill mid-write) is redone, the rest is kept
    path = a / "results.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:4]) + lines[4][:30])
    again = execute(tasks, a, workers=1, progress=False)
    assert again["skipped"] == 4 and again["ran"] == len(tasks) - 4
    snapshot = path.read_text()
    third = execute(tasks, a, workers=1, progress=False)
    assert third["ran"] == 0 and path.read_text() == snapshot
    execute(tasks, b, workers=2, progress=False)
    assert _metrics(a) == _metrics(b)
    assert all(s == "ok" for s, _ in _metrics(a).values())


def test_cli_sweep_writes_table_and_plots_and_resumes(spec, tmp_path, capsys):
    from arnnedvsc_ros.cli import main

    out = tmp_path / "sw"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    printed = capsys.readouterr().out
    # a readable ending: the counts, a scenario x controller table of medians, the files
    assert printed.startswith("runs: 12 (12 ran, 0 from an earlier sweep, 0 failed)"), printed
    assert "{" not in printed  # no JSON dump
    rows = load_results(out)
    scenarios = {r["scenario"] for r in rows.values()}
    controllers = sorted({r["controller"] for r in rows.values()})
    lines = printed.splitlines()
    head = next(i for i, line in enumerate(lines) if line.split()[:1] == ["scenario"])
    assert sorted(lines[head].split()[1:]) == controllers
    body = lines[head + 2:head + 2 + len(scenarios)]
    table = {line.split()[0]: line.split()[1:] for line in body}
    assert set(table) == scenarios
    # each cell is the median over the seeds, computed here from results.jsonl
    metric = lines[head - 1].split()[1]
    col = lines[head].split()[1:]
    for sc, cells in table.items():
        for c, cell in zip(col, cells, strict=True):
            vals = sorted(r["metrics"][metric] for r in rows.values()
                          if r["scenario"] == sc and r["controller"] == c)
            assert float(cell) == pytest.approx(vals[len(vals) // 2], rel=1e-3)
    s = run_sweep(spec, out, workers=1, progress=False)
    csv = (out / "results.csv").read_text().splitlines()
    assert len(csv) == 13 and csv[0].startswith("scenario,controller,set,seed,status")
    assert "drawn:reference.radius" in csv[0] and "chattering_steady" in csv[0]
    assert {p.split("/")[-1] for p in s["plots"]} >= {"box_rms_v_true.png",
                                                       "box_chattering.png"}
    again = run_sweep(spec, out, workers=1, progress=False)
    assert again["ran"] == 0 and again["skipped"] == 12
    assert (out / "results.csv").read_text().splitlines() == csv


def test_dask_local_cluster_equals_local(spec, tmp_path):
    distributed = pytest.importorskip("distributed")
    tasks = [r.task() for r in expand(load_spec(spec))][:6]
    execute(tasks, tmp_path / "local", workers=1, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        s = execute(tasks, tmp_path / "dask", scheduler=cluster.scheduler_address,
                    progress=False)
    assert s["ran"] == 6
    assert _metrics(tmp_path / "local") == _metrics(tmp_path / "dask")


def test_a_run_key_changes_with_the_kernels():
    """A stored run is reused only for the same parameters *and* the same compiled law and
    plant: another kernel source (its fingerprint) gives another key."""
    from arnnedvsc_ros.core import jit
    from arnnedvsc_ros.sweep.spec import run_key

    values = {"seed": 0, "dvsc.c1": 1.1}
    k = run_key(values)
    assert run_key(dict(values)) == k
    real = jit.fingerprint
    try:
        jit.fingerprint = lambda: "another kernel"
        assert run_key(values) != k
    finally:
        jit.fingerprint = real
