"""Tests of the Python module `kappa` (docs/python.md), run by the ctest `python`
(python/tests/run_tests.sh), which puts the build's module folder on PYTHONPATH and the
CLI's path in KAPPA_EXECUTABLE."""
import json
import math
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import kappa


def cylinder():
    return kappa.generate("cylinder", radius=1.0, height=1.0, segments=16, rings=7)


def cli(*args):
    exe = os.environ.get("KAPPA_EXECUTABLE")
    if not exe:
        pytest.skip("KAPPA_EXECUTABLE is not set (run through ctest -R python)")
    return subprocess.run([exe, *args], check=True, capture_output=True, text=True)


def test_optimize_minimal_matches_the_cli(tmp_path):
    V, F = cylinder()
    assert V.shape == (16 * 7, 3) and F.shape[1] == 3
    source = tmp_path / "cylinder.obj"
    kappa.write_mesh(str(source), V, F)
    V_read, F_read = kappa.read_mesh(str(source))
    assert np.array_equal(V_read, V) and np.array_equal(F_read, F)  # the CLI's input is V, F exactly

    result, history, fields = kappa.optimize(V, F, cls="minimal")

    cli("optimize", str(source), "--class", "minimal", "-o", str(tmp_path / "out.obj"),
        "--history", str(tmp_path / "history.json"), "--fields", str(tmp_path / "fields.ply"), "--quiet")
    V_cli, _ = kappa.read_mesh(str(tmp_path / "out.obj"))
    assert np.max(np.abs(result - V_cli)) <= 1e-12
    assert np.max(np.abs(result - V)) > 1e-3  # the run moved the cylinder towards a catenoid
    with open(tmp_path / "history.json") as f:
        h_cli = json.load(f)
    # The same document as --history, but for where the mesh came from.
    assert set(history) == set(h_cli)
    assert history["converged"] == h_cli["converged"] is True
    assert history["termination"] == h_cli["termination"]
    assert len(history["iterations"]) == len(h_cli["iterations"]) > 0
    for key in ("total", "hard", "fairness", "target"):
        assert math.isclose(history["best"][key], h_cli["best"][key], rel_tol=1e-9, abs_tol=1e-15)
    assert history["paraboloid"]["quantity"] == "H"
    assert history["paraboloid"]["result"] < history["paraboloid"]["initial"]
    assert history["recipe"]["class"] == "minimal"
    assert history["mesh_source"].startswith("numpy arrays")
    # The fields of --fields, as arrays of |V| values.
    assert fields["displacement"].shape == (len(V),)
    assert np.allclose(fields["displacement"], np.linalg.norm(result - V, axis=1), atol=1e-12)
    V_fields, _ = kappa.read_mesh(str(tmp_path / "fields.ply"))
    assert np.max(np.abs(V_fields - V_cli)) <= 1e-12


def test_optimize_options_reach_the_recipe():
    V, F = cylinder()
    _, history, _ = kappa.optimize(V, F, iterations=2)
    assert history["recipe"]["stop"]["max_iterations"] == 2
    assert len(history["iterations"]) <= 2
    # A recipe dict: the class and its stop settings.
    _, history, _ = kappa.optimize(V, F, recipe={"class": "minimal", "stop": {"max_iterations": 1}})
    assert len(history["iterations"]) == 1
    # Faces as a list of polygons give the same run as the array.
    a, _, _ = kappa.optimize(V, F, iterations=3)
    b, _, _ = kappa.optimize(V, F.tolist(), iterations=3)
    assert np.max(np.abs(a - b)) <= 1e-12  # parallel sums may round differently from run to run


def test_a_run_that_neither_converges_nor_improves_its_target_raises():
    V, F = cylinder()
    # Two minimal steps head for the catenoid (K < 0): by |K|, about zero on the cylinder,
    # the target got worse (the CLI's exit 8; docs/recipes.md, "When a run does not converge").
    with pytest.raises(RuntimeError, match="the target did not improve: K estimated by"):
        kappa.optimize(V, F, iterations=2, recipe={"estimate": {"quantity": "K"}})
    # By the class's own |H| the same steps improve it; the check is in the history.
    _, history, _ = kappa.optimize(V, F, iterations=2)
    assert history["converged"] is False
    assert history["target_check"]["improved"] is True
    assert history["target_check"]["statistic"] == "area-weighted mean"
    # Turned off, the run gives its result whatever the target did.
    _, history, _ = kappa.optimize(
        V, F, iterations=2, recipe={"estimate": {"quantity": "K"}, "stop": {"require_improvement": False}})
    assert history["target_check"]["improved"] is False


def long_run_mesh():
    return kappa.generate("cylinder", radius=1.0, height=1.0, segments=60, rings=31, perturb=0.02)


LONG_RUN = dict(cls="willmore", iterations=1000, recipe={"stop": {"energy_rtol": 0, "step_tol": 0}})


def test_ctrl_c_ends_a_run_with_the_best_iterate():
    # A run of 1000 iterations (116 s uninterrupted on the 2-core test machine, loaded,
    # 2026-12-15), sent SIGINT by its own process after 0.5 s: it ends at the next
    # iteration, not when the run would have ended (the bound leaves room for a machine
    # busy with other tests), and raises kappa.Interrupted carrying the result.
    V, F = long_run_mesh()
    signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    with pytest.raises(kappa.Interrupted) as caught:
        kappa.optimize(V, F, **LONG_RUN)
    timer.join()
    assert time.monotonic() - start < 20
    assert isinstance(caught.value, KeyboardInterrupt)  # code that catches Ctrl-C still does
    result, history, fields = caught.value.result
    assert history["termination"] == "interrupted" and history["converged"] is False
    n = len(history["iterations"])
    assert 0 < n < 1000
    assert f"interrupted at iteration {n}" in str(caught.value)
    # The best iterate: the positions of the best iteration, the fields of the result.
    assert result.shape == V.shape and np.all(np.isfinite(result))
    assert history["best_iteration"] > 0 and np.max(np.abs(result - V)) > 0
    assert np.allclose(fields["displacement"], np.linalg.norm(result - V, axis=1), atol=1e-12)
    # Without Ctrl-C the next run is not affected by the last one.
    _, h, _ = kappa.optimize(*cylinder(), iterations=2)
    assert h["termination"] != "interrupted"


def test_progress_callable_gets_each_iterations_history_record():
    V, F = cylinder()
    records = []
    _, history, _ = kappa.optimize(V, F, progress=records.append)
    assert len(records) == len(history["iterations"]) > 1
    assert [r["iteration"] for r in records] == list(range(1, len(records) + 1))
    for r, h in zip(records, history["iterations"]):
        assert r == h  # the same keys and values as the history's entries
    assert {"energy", "step", "time", "term_energy", "metrics"} <= set(records[0])


def test_progress_true_prints_the_cli_progress_line(capsys):
    V, F = cylinder()
    _, history, _ = kappa.optimize(V, F, iterations=3, progress=True)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 3
    for i, (line, record) in enumerate(zip(lines, history["iterations"]), 1):
        assert line.startswith(f"iter {i:>4}/3  total {record['energy']['total']:.3e}  hard ")
        assert f"  step {record['step']:.2e}  " in line
        assert f"  area {record['metrics']['area']:.3e}" in line  # the class's metric, as the CLI prints it
    # Default and progress=False: silent.
    kappa.optimize(V, F, iterations=2)
    kappa.optimize(V, F, iterations=2, progress=False)
    assert capsys.readouterr().err == ""


def test_an_exception_of_the_progress_callable_stops_the_run_and_is_raised():
    V, F = cylinder()

    class Enough(Exception):
        pass

    def stop_at_two(record):
        if record["iteration"] == 2:
            raise Enough("two is enough")

    with pytest.raises(Enough, match="two is enough") as caught:
        kappa.optimize(V, F, progress=stop_at_two)
    result, history, fields = caught.value.kappa_result
    assert history["termination"] == "interrupted"
    assert len(history["iterations"]) == 2
    assert result.shape == V.shape and "displacement" in fields
    with pytest.raises(TypeError, match="progress must be"):
        kappa.optimize(V, F, progress="yes")


def test_planar_on_quads_takes_boundary_and_params():
    V, F = kappa.generate("cylinder", radius=1.0, height=1.0, segments=12, rings=5, quad=True, perturb=0.01)
    assert F.shape[1] == 4
    result, history, fields = kappa.optimize(V, F, cls="planar", boundary="fixed", iterations=5)
    assert history["recipe"]["class"] == "planar"
    assert "planarity" in fields and fields["planarity"].shape == (len(F),)
    boundary = [v for v in range(len(V)) if abs(V[v, 2]) > 0.49]
    assert np.max(np.abs(result[boundary] - V[boundary])) == 0.0


def test_curvature_of_a_sphere():
    R = 2.0
    V, F = kappa.generate("sphere", radius=R, subdivisions=3)
    assert np.allclose(np.linalg.norm(V, axis=1), R)
    for method in ("shape-operator", "paraboloid", "jet", "cotan"):
        c = kappa.curvature(V, F, method=method)
        assert c["H"].shape == (len(V),)
        assert np.all(c["valid"] == 1), method  # closed: every vertex is interior
        assert np.max(np.abs(c["H"] * R - 1.0)) < 0.02, method  # H = +1/R with outward normals
        if method != "cotan":
            assert np.max(np.abs(c["K"] * R * R - 1.0)) < 0.05, method
    both = kappa.curvature(V, F)
    assert "paraboloid_H" in both and "H" in both


def test_curvature_of_an_open_mesh_marks_the_boundary():
    V, F = cylinder()
    c = kappa.curvature(V, F, method="paraboloid")
    boundary = np.abs(V[:, 2]) > 0.49
    assert np.all(np.isnan(c["H"][boundary])) and np.all(c["valid"][boundary] == 0)
    interior = ~boundary
    assert np.allclose(c["H"][interior], 0.5, rtol=0.05)  # a cylinder of radius 1: H = 1/2


def test_read_write_round_trip(tmp_path):
    V, F = cylinder()
    for ext in ("obj", "off", "ply"):
        path = str(tmp_path / ("m." + ext))
        kappa.write_mesh(path, V, F)
        V2, F2 = kappa.read_mesh(path)
        assert np.array_equal(V2, V) and np.array_equal(F2, F), ext
    # Fields into a PLY, and mixed polygons come back as a list of lists.
    path = str(tmp_path / "f.ply")
    kappa.write_mesh(path, V, F, fields={"height": V[:, 2]})
    V2, _ = kappa.read_mesh(path)
    assert np.array_equal(V2, V)
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0.5, 0]], dtype=float)
    polygons = [[0, 1, 2, 3], [1, 4, 2]]
    kappa.write_mesh(str(tmp_path / "p.obj"), square, polygons)
    V3, F3 = kappa.read_mesh(str(tmp_path / "p.obj"))
    assert np.array_equal(V3, square) and F3 == polygons


def test_classes_list_the_registry():
    classes = kappa.classes()
    assert "minimal" in classes and "planar" in classes
    assert "boundary" in classes["planar"]["params"]
    assert classes["cmc"]["params"]["H"]["help"]
    assert "terms" in classes["minimal"]["recipe"]
    assert "shape_operator" in kappa.terms() or len(kappa.terms()) > 5
    # A parameter that names a file says so (read from the recipe's folder).
    assert kappa.terms()["closeness_reference"]["params"]["reference"]["file"] is True
    assert "file" not in kappa.terms()["closeness_reference"]["params"]["strength"]


def test_plugin_dirs(tmp_path):
    # An extra folder without plugins adds nothing; the default plugins still load.
    assert "minimal" in kappa.classes(plugin_dirs=[str(tmp_path)])
    with pytest.raises(RuntimeError, match="plugin_dirs '.*' is not a folder"):
        kappa.classes(plugin_dirs=[str(tmp_path / "missing")])
    # Plugins are loaded once per process and set of folders: a new folder for this one.
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "libkappa_broken.so").write_text("not a library")
    V, F = cylinder()
    with pytest.raises(RuntimeError, match="cannot load plugin .*libkappa_broken.so"):
        kappa.optimize(V, F, iterations=1, plugin_dirs=str(broken))


def test_bad_input_raises():
    V, F = cylinder()
    with pytest.raises(ValueError, match=r"V must be an \(n, 3\) array, got shape \(112, 2\)"):
        kappa.optimize(V[:, :2], F)
    with pytest.raises(ValueError, match="integer"):
        kappa.optimize(V, F.astype(float))
    W = V.copy()
    W[5, 1] = np.nan
    with pytest.raises(ValueError, match="vertex 5"):
        kappa.optimize(W, F)
    G = F.copy()
    G[3, 2] = len(V)
    with pytest.raises(ValueError, match="face 3 refers to vertex 112, but there are 112 vertices"):
        kappa.optimize(V, G)
    with pytest.raises(ValueError, match="face 0 refers to vertex -1"):
        kappa.curvature(V, [[0, 1, -1]])
    with pytest.raises(ValueError, match="out of range"):
        kappa.curvature(V, np.array([[0, 1, 2**40]]))
    with pytest.raises(ValueError, match="not an integer"):
        kappa.optimize(V, [[0, 1, 2.5]])
    with pytest.raises(ValueError, match="unknown class 'nope'; valid: .*minimal"):
        kappa.optimize(V, F, cls="nope")
    with pytest.raises(ValueError, match="nope"):
        kappa.optimize(V, F, params={"nope": 1})
    with pytest.raises(ValueError, match="no faces"), \
            pytest.warns(UserWarning, match="112 vertices are referenced by no face"):
        kappa.optimize(V, np.zeros((0, 3), dtype=int))
    with pytest.raises(ValueError, match="'output' is not used"):
        kappa.optimize(V, F, recipe={"output": {"mesh": "x.obj"}})
    with pytest.raises(ValueError, match="'remesh' is not available from kappa.optimize"):
        kappa.optimize(V, F, recipe={"remesh": {"every": 5}})
    with pytest.raises(ValueError, match="unknown method 'nope'"):
        kappa.curvature(V, F, method="nope")
    with pytest.raises(ValueError, match="no such file|cannot"):
        kappa.read_mesh("/nonexistent/mesh.obj")
    with pytest.raises(ValueError, match="unsupported format '.xyz'"):
        kappa.write_mesh("mesh.xyz", V, F)
    with pytest.raises(ValueError, match="unknown shape|nope"):
        kappa.generate("nope")
