"""The Python package against known answers, the CLI's JSON and itself.

Run from a virtualenv with the package installed (``pip install ./python``):
``pytest python/tests``. The CLI comparisons run the release binary,
``target/release/trilimb`` (or ``$TRILIMB_CLI``), built by
``cargo build --release``.
"""

import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import trilimb

REPO = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("TRILIMB_CLI", REPO / "target" / "release" / "trilimb"))

# Fields that measure this run's wall time, not its numbers.
WALL_TIMES = {"wall_s", "solve_us"}


def without_wall_times(v):
    if isinstance(v, dict):
        return {k: without_wall_times(x) for k, x in v.items() if k not in WALL_TIMES}
    if isinstance(v, list):
        return [without_wall_times(x) for x in v]
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def cli_json(command):
    """The CLI's output for the command a Python result's stamp names."""
    assert CLI.is_file(), f"{CLI} is missing: run `cargo build --release` first"
    listing = json.loads(
        subprocess.run([str(CLI), "list", "--json"], capture_output=True, check=True).stdout
    )
    extra = sorted(set(listing["backends"]) - set(trilimb.backends()))
    assert not extra, (
        f"{CLI} was built with {extra}, the package without: "
        "run `cargo build --release` for the default build"
    )
    out = subprocess.run(
        [str(CLI), *command], capture_output=True, text=True, check=True, cwd=REPO
    )
    return json.loads(out.stdout)


def assert_same_as_cli(result):
    """`result` (a dict with a stamp) equals what its stamp's command prints,
    stamp included, wall times aside."""
    expected = cli_json(result["stamp"]["command"])
    assert without_wall_times(result) == without_wall_times(expected)


# ---- known answers ---------------------------------------------------------


def test_exp1_settles_to_one_common_posture_in_every_condition():
    # Identical muscle pairs and the same net activation: one posture
    # (paper Fig 6; docs/results.md: 136.59°, 218.68°, 133.56°).
    sim = trilimb.simulate("exp1", backend="reduced", duration=30.0)
    finals = np.array([run.record["final_deg"] for run in sim])
    assert finals.shape == (3, 3)
    assert np.allclose(finals, finals[0], atol=1e-3)
    assert np.allclose(finals[0], [136.59, 218.68, 133.56], atol=0.01)
    # The same posture as the equilibrium search finds, a second method.
    eq = trilimb.equilibria("exp1", condition="medium")
    stable = [e["angles_deg"] for e in eq["equilibria"] if e["stable"]]
    assert any(np.allclose(s, finals[0], atol=1e-3) for s in stable)


def test_fig3_eigenvalues_match_the_paper():
    # Fig 3: co-contraction damps the joint, λ = −0.0657 ± 0.161i at a = 0.25
    # and −0.1314 ± 0.114i at a = 0.5; undamped (±0.174i) without.
    printed = {"a0": (0.0, 0.174), "a0.25": (-0.0657, 0.161), "a0.5": (-0.1314, 0.114)}
    for condition, (re, im) in printed.items():
        lin = trilimb.linearize("fig3", condition=condition)
        eig = np.linalg.eigvals(lin["A"])
        lead = max(eig, key=lambda z: z.imag)
        assert lead.real == pytest.approx(re, abs=5e-4), condition
        assert lead.imag == pytest.approx(im, abs=5e-4), condition
        # The record's modes are the same eigenvalues.
        modes = sorted(m["eigenvalue"][1] for m in lin["modes"])
        assert modes[-1] == pytest.approx(lead.imag, rel=1e-9)


def test_fig4_equilibria_and_branch_point_match_the_paper():
    eq = trilimb.equilibria("fig4", condition="balanced")
    angles = sorted(round(e["angles_deg"][0]) for e in eq["equilibria"])
    assert angles == [76, 180, 284]
    stability = {round(e["angles_deg"][0]): e["stable"] for e in eq["equilibria"]}
    assert stability == {76: True, 180: False, 284: True}
    imbalanced = trilimb.equilibria("fig4", condition="imbalanced")
    assert [round(e["angles_deg"][0]) for e in imbalanced["equilibria"]] == [292]
    # Fig 4C: the pitchfork at a = 0.17, at 180°.
    cont = trilimb.continuation("fig4")
    assert cont["analysis"] == "joint"
    (bp,) = cont["branch_points"]
    assert round(bp["a"], 2) == 0.17
    assert bp["angles_deg"][0] == pytest.approx(180.0, abs=1e-6)


def test_exp2_basin_shares_sum_to_one_with_intervals_around_them():
    r = trilimb.basins("exp2", "extreme", grid=0, samples=400)
    shares = r["monte_carlo"]["shares"]
    assert sum(s["count"] for s in shares) == 400
    assert sum(s["share"] for s in shares) == pytest.approx(1.0)
    for s in shares:
        lo, hi = s["ci95"]
        assert lo <= s["share"] <= hi
    assert len(r["attractors"]) == 6  # Fig 7: six postures under extreme


# ---- arrays ----------------------------------------------------------------


def test_trajectory_arrays_have_documented_shapes_and_dtypes():
    sim = trilimb.simulate("exp1", condition="medium")
    assert len(sim) == len(trilimb.backends())
    listing = cli_json(["list", "--json"])
    joints = {e["name"]: e["joints"] for e in listing["engines"] if e["available"]}
    for run in sim:
        n = len(run.t)
        assert n == 1001  # 10 s sampled every 0.01 s
        for name, shape in [
            ("t", (n,)),
            ("theta", (n, 3)),
            ("omega", (n, 3)),
            ("tips", (n, 3, 2)),
            ("energy", (n,)),
        ]:
            a = getattr(run, name)
            assert isinstance(a, np.ndarray) and a.dtype == np.float64, name
            assert a.shape == shape, (run.backend, name, a.shape)
        # Engines whose joints are exact (the CLI's `list --json` says
        # which) report no gaps.
        exact = joints[run.backend] == "exact"
        assert run.gaps.shape == ((n, 0) if exact else (n, 3)), run.backend
        assert run.status == "finished"
        # The arrays are the record's numbers: radians here, degrees there.
        assert np.allclose(np.degrees(run.theta[0]), run.record["initial_deg"])
        assert run.t[-1] == pytest.approx(run.record["t_end_s"])
        assert run.cost["rhs_evals"] == run.record["rhs_evals"]
    lin = trilimb.linearize("exp1")
    assert lin["A"].dtype == np.float64 and lin["A"].shape == (6, 6)
    assert lin["B"].shape == (6, 6)
    assert lin["state"][:3] == ["theta1", "theta2", "theta3"]


def test_the_hand_stiffness_and_the_damping_ratio_reach_python():
    st = trilimb.statics("selen-arm", [230, 270], aims=["hand-stiffness>=150"])
    assert st["status"] == "solved"
    assert st["hand"]["ellipse"]["minor_n_per_m"] >= 150 * (1 - 1e-7)
    k = np.array(st["hand"]["symmetric_n_per_m"])
    assert np.linalg.eigvalsh(k).min() == pytest.approx(st["hand"]["ellipse"]["minor_n_per_m"])
    assert trilimb.statics("exp1", [120, 100, 90], aims=["damping-ratio=0.3"])["damping_ratio_min"] >= 0.3
    lin = trilimb.linearize("selen-arm", condition="biarticular")
    assert lin["hand"]["status"] == "defined" and lin["hand"]["ellipse"]["shape"] >= 1.0


# ---- errors ----------------------------------------------------------------


def test_a_bad_condition_is_a_value_error_naming_it():
    with pytest.raises(ValueError, match="unknown condition `nope`"):
        trilimb.simulate("exp1", condition="nope")
    with pytest.raises(ValueError, match="nope"):
        trilimb.equilibria("exp1", condition="nope")


def test_bad_input_raises_value_error_with_the_cli_message():
    cases = [
        (lambda: trilimb.scenario("no-such-scenario"), "no-such-scenario"),
        (lambda: trilimb.simulate("exp1", backend="bullet"), "unknown backend `bullet`"),
        (lambda: trilimb.simulate("exp1", duration=-1.0), "--duration: duration = -1"),
        (lambda: trilimb.simulate("exp1", duration=math.nan), "--duration = NaN is out of range"),
        (lambda: trilimb.simulate("exp1", method="euler"), "--method"),
        (lambda: trilimb.linearize("exp1", at=[1.0, 2.0]), "--at has 2 angles"),
        (lambda: trilimb.basins("exp2", "extreme", samples=-1), "--samples = -1"),
        (lambda: trilimb.basins("exp2", "extreme", grid=3000), "--grid"),
        (lambda: trilimb.statics("exp1", [20, 30, 10]), "out of range"),
        (lambda: trilimb.scenario("fig4").with_overrides({"muscles.A.nope": 1.0}), "nope"),
        (lambda: trilimb.Scenario.from_toml("name = 3"), "<string>"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError, match=message.replace("[", r"\[")):
            call()


def test_the_cli_prints_the_same_message_for_the_same_bad_input():
    with pytest.raises(ValueError) as e:
        trilimb.simulate("exp1", condition="nope")
    out = subprocess.run(
        [str(CLI), "simulate", "exp1", "--condition", "nope"], capture_output=True, text=True
    )
    assert out.returncode == 2
    assert out.stderr.strip() == f"error: {e.value}"


# The joint-limit scenario of the Rust tests (tests/joint_limit.rs).
PULLED_THROUGH = (REPO / "tests" / "common" / "pulled_through.toml").read_text()


def test_a_run_that_ends_early_is_a_status_not_an_exception():
    # The flexor alone pulls the joint to the end of its muscles' range.
    sc = trilimb.Scenario.from_toml(PULLED_THROUGH, "limit.toml")
    sim = trilimb.simulate(sc, backend="reduced")
    (run,) = sim
    assert run.status == "joint_limit"
    assert "joint 1" in run.detail
    assert 0.0 < run.t[-1] < 60.0
    assert np.all(np.isfinite(run.theta))
    assert run.theta[-1, 0] == pytest.approx(0.3 * math.pi, abs=1e-3)
    # An unreachable posture is a status too.
    st = trilimb.statics("exp1", [60, 60, 60])
    assert st["status"] == "infeasible" and st["reason"]


# ---- the GIL ---------------------------------------------------------------


def test_the_gil_is_released_during_a_long_simulate():
    ticks = 0
    done = threading.Event()

    def ticker():
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    time.sleep(0.01)
    before = ticks
    start = time.perf_counter()
    trilimb.simulate("exp2", backend="reduced")  # 600 runs, about 0.5 s
    elapsed = time.perf_counter() - start
    during = ticks - before
    done.set()
    t.join()
    # A ticker sleeping 1 ms gets about one tick per ms with the GIL free;
    # with it held it would get none until the call returns.
    assert elapsed > 0.1, f"the run took only {elapsed:.3f} s: too short to tell"
    print(f"{during} ticks in {elapsed:.3f} s")
    assert during > 0.1 * elapsed / 0.001, f"{during} ticks in {elapsed:.3f} s"


# ---- equality with the CLI -------------------------------------------------


def test_simulate_equals_the_cli_json():
    sim = trilimb.simulate("exp2", backend="reduced", condition="strong")
    assert sim.stamp["command"] == [
        "simulate", "exp2", "--backend", "reduced", "--condition", "strong", "--json"
    ]
    assert_same_as_cli(sim.to_dict())


def test_simulate_with_duration_and_method_equals_the_cli_json():
    sim = trilimb.simulate("exp1", backend="reduced", duration=2.5, method="rodas5p")
    assert_same_as_cli(sim.to_dict())


@pytest.mark.parametrize(
    "call",
    [
        lambda: trilimb.equilibria("fig4"),
        lambda: trilimb.equilibria("exp2", condition="extreme"),
        lambda: trilimb.continuation("fig4"),
        lambda: trilimb.continuation("fig5"),
        lambda: trilimb.linearize("exp1", condition="strong"),
        lambda: trilimb.linearize("fig4", at=[100.0]),
        lambda: trilimb.statics("exp1", [120, 150, 140], aims=["cocontraction=0.3"]),
        lambda: trilimb.statics("selen-arm", [230, 270], aims=["effort", "hand-stiffness=150"]),
        lambda: trilimb.statics("exp1", [120, 100, 90], aims=["damping-ratio=0.3"]),
        lambda: trilimb.statics_map("exp1", grid=5),
        lambda: trilimb.basins("exp2", "extreme", grid=6, samples=200, seed=7),
        lambda: trilimb.compare("exp1", backends=["reduced", "newton-euler@ks=1e6"]),
    ],
    ids=[
        "equilibria", "equilibria-condition", "continuation-joint", "continuation-cusp",
        "linearize", "linearize-at", "statics", "statics-hand", "statics-damping-ratio",
        "statics-map", "basins", "compare",
    ],
)
def test_each_command_equals_the_cli_json(call):
    assert_same_as_cli(call())


def test_a_scenario_file_and_overrides_run_like_the_cli(tmp_path):
    sc = trilimb.scenario("fig4").with_overrides({"muscles.A.x0": 2.9})
    assert sc.field("muscles.A.x0") == 2.9
    path = tmp_path / "fig4-x0.toml"
    path.write_text(sc.text)
    r = trilimb.equilibria(str(path), condition="balanced")
    assert r["stamp"]["command"][1] == str(path)
    assert_same_as_cli(r)
    # The overridden scenario is another limb: its equilibria moved.
    base = trilimb.equilibria("fig4", condition="balanced")
    assert r["equilibria"][0]["angles_deg"] != base["equilibria"][0]["angles_deg"]


def test_sweep_and_merge_write_what_the_cli_writes(tmp_path):
    params = ["muscles.kpe=0.1:0.2:2"]
    whole = trilimb.sweep("fig4", params)
    assert whole["jobs_total"] == 4 and len(whole["records"]) == 4
    assert whole["summary"] and whole["shard"] is None
    cli = tmp_path / "cli.json"
    subprocess.run(
        [str(CLI), "sweep", "fig4", "--param", params[0], "--out", str(cli)],
        capture_output=True, check=True,
    )
    assert whole == json.loads(cli.read_text())
    # Two shards from Python, merged by Python: the whole sweep again.
    paths = []
    for k in (1, 2):
        shard = trilimb.sweep("fig4", params, shard=f"{k}/2")
        assert shard["shard"] == {"index": k, "count": 2} and shard["summary"] is None
        path = tmp_path / f"shard-{k}.json"
        path.write_text(json.dumps(shard))
        paths.append(path)
    assert trilimb.merge(paths) == whole
    with pytest.raises(ValueError, match="shard 2 of 2 missing"):
        trilimb.merge(paths[:1])
    with pytest.raises(ValueError, match="--param"):
        trilimb.sweep("fig4", ["muscles.kpe=0.1:0.2"])


def test_help_and_docstrings_are_there():
    for f in [
        trilimb.simulate, trilimb.compare, trilimb.equilibria, trilimb.continuation,
        trilimb.linearize, trilimb.statics, trilimb.statics_map, trilimb.basins,
        trilimb.sweep, trilimb.merge,
        trilimb.scenario, trilimb.scenarios, trilimb.backends,
    ]:
        assert f.__doc__ and len(f.__doc__) > 20, f.__name__
        assert f.__text_signature__, f.__name__
    assert "numpy" in trilimb.Trajectory.__doc__
    stubs = Path(trilimb.__file__).parent / "_trilimb.pyi"
    assert stubs.is_file() and (Path(trilimb.__file__).parent / "py.typed").is_file()


def test_each_commands_keywords_are_its_cli_flags_with_the_clis_defaults():
    import ast

    stubs = Path(trilimb.__file__).parent / "_trilimb.pyi"
    tree = ast.parse(stubs.read_text())
    signatures = {f.name: f.args for f in tree.body if isinstance(f, ast.FunctionDef)}
    for name, default_of in [
        ("simulate", "simulate"), ("compare", "compare"), ("equilibria", "equilibria"),
        ("linearize", "linearize"), ("statics", "statics"), ("statics_map", "statics-map"),
        ("basins", "basins"), ("sweep", "sweep"),
    ]:
        defaults = trilimb.options(default_of)
        args = signatures[name]
        stubbed = [a.arg for a in args.args[1:] + args.kwonlyargs]
        assert sorted(stubbed) == sorted(defaults), name
        # Every keyword the library declares is taken, and one it does not
        # declare is refused, naming it.
        with pytest.raises(ValueError, match="unknown option `nosuch`"):
            getattr(trilimb, name)("fig4", *(["x"] * (len(args.args) - 1)), nosuch=1)
    assert trilimb.options("statics-map")["grid"] == 50
    assert trilimb.options("basins")["backend"] == "reduced"
    assert trilimb.options("simulate")["backend"] == "all"
    with pytest.raises(ValueError, match="--grid"):
        trilimb.statics_map("exp1", grid=-1)
    with pytest.raises(ValueError, match="--grid"):
        trilimb.statics_map("exp1", grid=2.5)
    # None keeps the default, as the old signatures' `=None` did.
    assert trilimb.statics_map("exp1", grid=None, fixed=None, margin=None)["grid"] == 50
    with pytest.raises(ValueError, match="unknown command"):
        trilimb.options("nosuch")


def test_the_quickstart_example_runs_and_prints_the_branch_point(tmp_path):
    out = subprocess.run(
        [sys.executable, str(REPO / "examples" / "quickstart.py")],
        capture_output=True, text=True, check=True, cwd=tmp_path,
    ).stdout
    assert "branch point (continuation): a = 0.172" in out
    assert "0.16:1  0.18:3" in out  # one equilibrium, then three
    assert "Exp 2, extreme co-contraction" in out and "E6" in out


# ---- the explorer's computations against the server's JSON -----------------

# (scenario, endpoint, function, the endpoint's JSON body as keywords)
EXPLORER_CALLS = [
    ("fig4", "joint", "joint_view", {"aA": 0.3, "aB": 0.3, "omega_max": 2.0}),
    (
        "fig4",
        "joint/trajectory",
        "joint_trajectory",
        {"joint": {"aA": 0.3, "aB": 0.3}, "theta_deg": 150.0, "omega": 0.0, "duration": 5.0},
    ),
    ("exp2", "limb/equilibria", "limb_equilibria", {"activations": [[0.9, 0.9]] * 3}),
    (
        "exp1",
        "limb/release",
        "limb_release",
        {"theta_deg": [110.0, 220.0, 225.0], "backends": ["reduced"], "duration": 2.0},
    ),
    ("arm9", "limb/equilibria", "limb_equilibria", {}),
    (
        "exp1",
        "statics",
        "statics_request",
        {"target_deg": [150.0, 200.0, 160.0], "aims": ["effort", "stiffness=30"]},
    ),
]


@pytest.fixture(scope="module")
def server():
    """`trilimb serve --port 0` (the release binary), its URL."""
    assert CLI.is_file(), f"{CLI} is missing: run `cargo build --release` first"
    p = subprocess.Popen(
        [str(CLI), "serve", "--port", "0"], stdout=subprocess.PIPE, text=True, cwd=REPO
    )
    try:
        url = p.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:"), url
        yield url.rstrip("/") + "/"
    finally:
        p.send_signal(2)  # SIGINT: the server stops with exit 0
        p.wait(timeout=20)


def post(url, path, body):
    import urllib.request

    request = urllib.request.Request(
        url + path,
        data=json.dumps(body).encode(),
        headers={"Content-Type": "application/json"},
        method="POST",
    )
    with urllib.request.urlopen(request, timeout=120) as answer:
        return json.loads(answer.read())


@pytest.mark.parametrize("name,endpoint,function,body", EXPLORER_CALLS)
def test_the_explorers_computations_equal_the_servers_json(server, name, endpoint, function, body):
    ours = dict(getattr(trilimb, function)(name, **body))
    stamp = ours.pop("stamp")
    assert stamp["command"] == ["serve", name, f"POST /api/scenarios/{name}/{endpoint}"]
    theirs = post(server, f"api/scenarios/{name}/{endpoint}", body)
    assert without_wall_times(ours) == without_wall_times(theirs)


def test_an_explorer_option_it_does_not_take_is_a_value_error():
    with pytest.raises(ValueError, match="unknown field"):
        trilimb.joint_view("fig4", aX=0.1)
    with pytest.raises(ValueError, match="out of range"):
        trilimb.joint_view("fig4", aA=2.0)
