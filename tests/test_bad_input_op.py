"""Bad input to the orienteering commands (`op solve`, `bench op`, `crossval op`, `demo`, `bench startup`) and to
their Python entry points is refused before any work: through the CLI exit status 2, nothing on stdout, one line
``error: ...`` naming the option and its allowed range, no traceback; in Python the project's own error type."""

from __future__ import annotations

import math

import pytest

from airsurv_opt.errors import InstanceError, ParameterError
from cli_run import assert_refused

TIME_LIMIT = r"^error: --time-limit: must be a finite number > 0, got "


@pytest.fixture
def op_files(tmp_path):
    """A folder named like an instance file, a missing file, malformed JSON and text files."""
    (tmp_path / "folder.txt").mkdir()
    (tmp_path / "broken.json").write_text('{"points": [[0, 0],')
    (tmp_path / "short.txt").write_text("10 1\n0 0 0\n1 zz 0\n")
    return tmp_path


# ---------------------------------------------------------------------------------------------- op solve


@pytest.mark.parametrize("args, match", [
    (["coverage/scenario-1"], r"coverage/scenario-1: belongs to family 'coverage', not 'op'; op instances: op/base-loop-20, .*op/tiny-6$"),
    (["placement/ex1"], r"belongs to family 'placement', not 'op'"),
    (["{d}/folder.txt"], r"folder\.txt: is a folder, not an instance file$"),
    (["{d}/missing.txt"], r"missing\.txt: file not found \(nor an embedded op instance: op/base-loop-20"),
    (["{d}/broken.json"], r"broken\.json: line 1: invalid JSON"),
    (["{d}/short.txt"], r"short\.txt:3: field 'y': not a number: 'zz'"),
    (["nosuch"], r"^error: unknown op instance 'nosuch'; available: op/base-loop-20, op/default-40"),
    (["op/tiny-6", "--method", "heuristic", "--seed", "-1"], r"^error: --seed: must be an integer >= 0, got -1$"),
    (["op/tiny-6", "--time-limit", "inf"], TIME_LIMIT + "inf$"),
    (["op/tiny-6", "--time-limit", "-1"], TIME_LIMIT + r"-1\.0$"),
    (["op/tiny-6", "--time-limit", "0"], TIME_LIMIT + r"0\.0$"),
    (["op/tiny-6", "--time-limit", "nan"], TIME_LIMIT + "nan$"),
    (["op/tiny-6", "--method", "foo"], r"^error: --method: must be one of bc, highs, mtz, scip, heuristic, cgw, ea, got 'foo'$"),
    (["op/tiny-6", "--gap", "1"], r"^error: --gap: must be a finite number >= 0 and < 1, got 1\.0$"),
    (["op/tiny-6", "--gap", "-0.5"], r"^error: --gap: must be a finite number >= 0 and < 1, got -0\.5$"),
    (["op/tiny-6", "--time-limit", "abc"], r"^error: Invalid value for '--time-limit'.*op solve --help"),
    ([], r"^error: Missing argument '(?i:instance)'"),
], ids=["other-family", "placement", "folder", "missing-file", "broken-json", "bad-text", "unknown-name",
        "negative-seed", "tl-inf", "tl-negative", "tl-zero", "tl-nan", "method", "gap-1", "gap-negative",
        "tl-not-a-number", "no-instance"])
def test_op_solve_refuses(op_files, args, match):
    assert_refused("op", "solve", *[a.replace("{d}", str(op_files)) for a in args], match=match)


# ---------------------------------------------------------------------------------------------- bench op


@pytest.mark.parametrize("args, match", [
    (["--method", "foo"], r"^error: --method: must be one of bc, highs, mtz, scip, none, got 'foo'$"),
    (["--method", "heuristic"], r"^error: --method: must be one of bc, highs, mtz, scip, none, got 'heuristic'$"),
    (["--time-limit", "-1"], TIME_LIMIT + r"-1\.0$"),
    (["--time-limit", "inf"], TIME_LIMIT + "inf$"),
    (["--seed", "-1"], r"^error: --seed: must be an integer >= 0, got -1$"),
], ids=["method", "heuristic-is-not-exact", "tl-negative", "tl-inf", "negative-seed"])
def test_bench_op_refuses_before_writing(tmp_path, args, match):
    out = tmp_path / "out"
    assert_refused("bench", "op", *args, "--out", str(out), match=match, cwd=tmp_path)
    assert sorted(tmp_path.iterdir()) == []  # neither --out nor the default folder was created


def test_bench_op_default_out_is_not_written_on_bad_input(tmp_path):
    assert_refused("bench", "op", "--time-limit", "0", match=TIME_LIMIT, cwd=tmp_path)
    assert not (tmp_path / "airsurv-runs").exists()


def test_bench_op_only_matching_nothing(tmp_path, op_data):
    out = tmp_path / "out"
    assert_refused("bench", "op", "--only", "zzzz", "--data", str(op_data.parent), "--out", str(out),
                   match=r"^error: --only: no instance path under .*op contains 'zzzz'$")
    assert not out.exists()


def test_bench_op_out_that_is_a_file(tmp_path):
    f = tmp_path / "results.md"
    f.write_text("keep me")
    assert_refused("bench", "op", "--out", str(f), match=r"^error: --out: .*results\.md exists and is not a folder$")
    assert f.read_text() == "keep me"


def test_bench_op_missing_data_folder(tmp_path):
    assert_refused("bench", "op", "--data", str(tmp_path / "nowhere"), "--out", str(tmp_path / "out"),
                   match=r"^error: --data: no OP benchmark set \(op/optima\.tsv\) under .*nowhere")
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------- crossval op, demo, startup


@pytest.mark.parametrize("args, match", [
    (["crossval", "op", "op/tiny-6", "--time-limit", "-1"], TIME_LIMIT + r"-1\.0$"),
    (["crossval", "op", "op/tiny-6", "--time-limit", "nan"], TIME_LIMIT + "nan$"),
    (["crossval", "op", "op/tiny-6", "--method", "foo"], r"^error: --method: must be one of bc, highs, mtz, scip, "),
    (["crossval", "op", "op/tiny-6", "--seed", "-3"], r"^error: --seed: must be an integer >= 0, got -3$"),
    (["crossval", "op", "op/tiny-6", "coverage/scenario-1"], r"belongs to family 'coverage', not 'op'"),
    (["crossval", "op", "op/tiny-6", "--out", "{d}"], r"^error: --out: .* is a folder, not a file$"),
    (["demo", "--time-limit", "-1"], TIME_LIMIT + r"-1\.0$"),
    (["demo", "--time-limit", "inf"], TIME_LIMIT + "inf$"),
    (["demo", "--seed", "-1"], r"^error: --seed: must be an integer >= 0, got -1$"),
    (["demo", "coverage/scenario-1"], r"belongs to family 'coverage', not 'op'"),
    (["bench", "startup", "--rounds", "0"], r"^error: --rounds: must be an integer >= 1, got 0$"),
], ids=["crossval-tl-negative", "crossval-tl-nan", "crossval-method", "crossval-seed", "crossval-other-family",
        "crossval-out-folder", "demo-tl-negative", "demo-tl-inf", "demo-seed", "demo-other-family",
        "startup-rounds"])
def test_other_op_commands_refuse(tmp_path, args, match):
    assert_refused(*[a.replace("{d}", str(tmp_path)) for a in args], match=match, cwd=tmp_path)
    assert sorted(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------------- Python entry points


@pytest.fixture(scope="module")
def tiny():
    from airsurv_opt.instances import load

    return load("op/tiny-6")


@pytest.mark.parametrize("kwargs, match", [
    ({"method": "foo"}, r"^method: must be one of bc, highs, mtz, scip, heuristic, cgw, ea, got 'foo'$"),
    ({"seed": -1}, r"^seed: must be an integer >= 0, got -1$"),
    ({"seed": 1.5}, r"^seed: must be an integer >= 0"),
    ({"time_limit": math.inf}, r"^time_limit: must be a finite number > 0, got inf$"),
    ({"time_limit": -1}, r"^time_limit: must be a finite number > 0, got -1$"),
    ({"time_limit": 0}, r"^time_limit: must be a finite number > 0, got 0$"),
    ({"time_limit": math.nan}, r"^time_limit: must be a finite number > 0, got nan$"),
    ({"mip_gap": 1.0}, r"^mip_gap: must be a finite number >= 0 and < 1, got 1\.0$"),
    ({"mip_gap": -0.1}, r"^mip_gap: must be a finite number >= 0 and < 1, got -0\.1$"),
])
@pytest.mark.parametrize("method", ["heuristic", "bc"])
def test_solve_op_refuses(tiny, kwargs, match, method):
    from airsurv_opt.orienteering import solve_op

    with pytest.raises(ParameterError, match=match):
        solve_op(tiny, **{"method": method, **kwargs})


def test_solve_op_refuses_another_family_s_instance():
    from airsurv_opt.instances import load
    from airsurv_opt.orienteering import solve_op

    with pytest.raises(InstanceError, match=r"^inst: expected an OP instance \(OPInstance\), got CoverageInstance$"):
        solve_op(load("coverage/scenario-1"), "heuristic")


@pytest.mark.parametrize("kwargs, match", [
    ({"seed": -1}, r"^seed: must be an integer >= 0, got -1$"),
    ({"time_limit": -1.0}, r"^time_limit: must be a finite number >= 0, got -1\.0$"),
    ({"time_limit": math.inf}, r"^time_limit: must be a finite number >= 0, got inf$"),
])
def test_heuristic_entry_refuses(tiny, kwargs, match):
    from airsurv_opt.heuristics.orienteering import solve_op_heuristic

    with pytest.raises(ParameterError, match=match):
        solve_op_heuristic(tiny, **kwargs)


@pytest.mark.parametrize("entry", ["scip", "highs"])
def test_exact_backends_refuse_an_infinite_time_limit(tiny, entry):
    if entry == "scip":
        from airsurv_opt.solve.scip_op import solve_op_scip as solve
    else:
        from airsurv_opt.solve.highs_op import solve_op_highs as solve
    with pytest.raises(ParameterError, match=r"^time_limit: must be a finite number > 0, got inf$"):
        solve(tiny, time_limit=math.inf)


@pytest.mark.parametrize("spec, match", [
    ("coverage/scenario-1", r"belongs to family 'coverage', not 'op'"),
    ("{d}/folder.txt", r"is a folder, not an instance file$"),
    ("{d}/missing.json", r"file not found"),
    ("{d}/broken.json", r"invalid JSON"),
])
def test_open_op_refuses(op_files, spec, match):
    from airsurv_opt.instances import open_op

    with pytest.raises(InstanceError, match=match):
        open_op(spec.replace("{d}", str(op_files)))


def test_read_op_file_names_a_folder(tmp_path):
    from airsurv_opt.instances import read_op_file

    with pytest.raises(InstanceError, match=r"is a folder, not an instance file$"):
        read_op_file(tmp_path)


@pytest.mark.parametrize("kwargs, match", [
    ({"method": "foo"}, r"^method: must be one of bc, highs, mtz, scip, none, got 'foo'$"),
    ({"time_limit": -1}, r"^time_limit: must be a finite number > 0"),
    ({"time_limit": math.inf}, r"^time_limit: must be a finite number > 0"),
    ({"seed": -1}, r"^seed: must be an integer >= 0"),
    ({"only": "zzzz"}, r"^only: no instance path under .* contains 'zzzz'$"),
    ({"data_dir": "/no/such/folder"}, r"^data: no OP benchmark set"),
])
def test_run_op_benchmark_refuses_before_writing(tmp_path, op_data, kwargs, match):
    from airsurv_opt.benchmarks.op import run_op_benchmark

    out = tmp_path / "out"
    with pytest.raises(ParameterError, match=match):
        run_op_benchmark(**{"data_dir": op_data.parent, "out_dir": out, "progress": False, **kwargs})
    assert not out.exists()


def test_run_op_benchmark_refuses_a_file_as_out_dir(tmp_path):
    from airsurv_opt.benchmarks.op import run_op_benchmark

    f = tmp_path / "op.md"
    f.write_text("")
    with pytest.raises(ParameterError, match=r"^out_dir: .* exists and is not a folder$"):
        run_op_benchmark(out_dir=f, progress=False)


@pytest.mark.parametrize("specs, kwargs, error, match", [
    (["op/tiny-6"], {"time_limit": -1}, ParameterError, r"^time_limit: must be a finite number > 0"),
    (["op/tiny-6"], {"time_limit": math.nan}, ParameterError, r"^time_limit: must be a finite number > 0"),
    (["op/tiny-6"], {"exact_method": "heuristic"}, ParameterError, r"^exact_method: must be one of bc, highs, "),
    (["op/tiny-6"], {"seed": -1}, ParameterError, r"^seed: must be an integer >= 0"),
    (["op/tiny-6"], {"out": "{d}"}, ParameterError, r"^out: .* is a folder, not a file$"),
    ([], {}, ParameterError, r"^specs: no instance given$"),
    ("op/tiny-6", {}, ParameterError, r"^specs: expected a list"),
    (["op/tiny-6", "coverage/scenario-1"], {}, InstanceError, r"belongs to family 'coverage'"),
])
def test_run_crossval_op_refuses(tmp_path, specs, kwargs, error, match):
    from airsurv_opt.crossval import run_crossval_op

    kwargs = {k: v.replace("{d}", str(tmp_path)) if isinstance(v, str) else v for k, v in kwargs.items()}
    with pytest.raises(error, match=match):
        run_crossval_op(specs, **kwargs)
    assert sorted(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kwargs, match", [
    ({"rounds": 0}, r"^rounds: must be an integer >= 1, got 0$"),
    ({"rounds": 1, "out_dir": "{f}"}, r"^out_dir: .* exists and is not a folder$"),
])
def test_run_startup_benchmark_refuses(tmp_path, kwargs, match):
    from airsurv_opt.benchmarks.startup import run_startup_benchmark

    f = tmp_path / "file"
    f.write_text("")
    kwargs = {k: v.replace("{f}", str(f)) if isinstance(v, str) else v for k, v in kwargs.items()}
    with pytest.raises(ParameterError, match=match):
        run_startup_benchmark(**{"out_dir": tmp_path / "out", **kwargs})
    assert not (tmp_path / "out").exists()
