"""``romanesco experiment``: each quick experiment end to end, its checks and its refusals."""

from __future__ import annotations

import csv
import dataclasses
import doctest
import json
from pathlib import Path
from typing import Any

import pytest

import romanesco.experiments
from romanesco.cli import main
from romanesco.discretise import DISCRETISERS, resolve_discretiser
from romanesco.envs import make
from romanesco.errors import SpecError
from romanesco.experiments import _compare, _exp1, _exp2, _exp3, _exp4, _runs
from romanesco.search import SearchInterrupted
from romanesco.tree import Leaf

PNG = b"\x89PNG\r\n\x1a\n"


def _csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(newline="") as stream:
        reader = csv.DictReader(stream)
        return list(reader.fieldnames or []), list(reader)


@pytest.fixture(scope="module")
def exp1_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("exp1")
    assert main(["experiment", "exp1", "--quick", "--quiet", "--out", str(out)]) == 0
    return out


def test_exp1_writes_csv_markdown_and_plot(exp1_out: Path) -> None:
    assert sorted(p.name for p in exp1_out.iterdir()) == [
        "exp1-broccoli-mcc.png",
        "exp1.csv",
        "exp1.md",
    ]
    assert (exp1_out / "exp1-broccoli-mcc.png").read_bytes().startswith(PNG)
    columns, rows = _csv(exp1_out / "exp1.csv")
    assert tuple(columns) == _exp1.COLUMNS
    assert [(r["n_actions"], r["search"]) for r in rows] == [
        (str(n), search) for n in _exp1.QUICK_SIZES for search in ("pruned", "naive")
    ]
    markdown = (exp1_out / "exp1.md").read_text()
    assert markdown.startswith("# Experiment 1")
    assert "Pruned and naive search found the same tree" in markdown


def test_exp1_pruned_and_naive_agree_bit_for_bit(exp1_out: Path) -> None:
    _, rows = _csv(exp1_out / "exp1.csv")
    for pruned, naive in zip(rows[::2], rows[1::2], strict=True):
        assert pruned["prune"] == "True" and naive["prune"] == "False"
        assert naive["same_as_pruned"] == "True"
        assert pruned["score_hex"] == naive["score_hex"] == float(pruned["score"]).hex()
        assert pruned["tree"] == naive["tree"]
        # Pruning rolls out fewer trees than the naive search, which rolls out the whole space.
        assert int(pruned["trees_considered"]) < int(naive["trees_considered"])
        actions = resolve_discretiser(pruned["actions"]).action_set(make("broccoli/mcc").spec)
        assert pruned["action_values"] == " ".join(repr(a) for a in actions.values)


def test_exp1_reports_a_naive_search_that_disagrees(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real = _exp1.run_search

    def wrong_naive(*args: Any, prune: bool = True) -> _runs.Run:
        found = real(*args, prune=prune)
        if prune:
            return found
        # A naive search that lost the last ulp of its score.
        result = found.result
        wrong = dataclasses.replace(result, score=float.fromhex(result.score.hex()) - 1e-9)
        return dataclasses.replace(found, result=wrong)

    monkeypatch.setattr(_exp1, "run_search", wrong_naive)
    out = tmp_path / "out"
    assert main(["experiment", "exp1", "--quick", "--quiet", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("check failed: broccoli/mcc uniform:") == len(_exp1.QUICK_SIZES)
    _, rows = _csv(out / "exp1.csv")
    assert {r["same_as_pruned"] for r in rows if r["search"] == "naive"} == {"False"}
    assert "CHECK FAILED" in (out / "exp1.md").read_text()


def test_exp1_skips_naive_searches_over_the_cap_and_says_so(tmp_path: Path) -> None:
    out = tmp_path / "out"
    code = main(
        ["experiment", "exp1", "--quick", "--quiet", "--naive-cap", "1e-9", "--out", str(out)]
    )
    assert code == 0
    _, rows = _csv(out / "exp1.csv")
    naive = [r for r in rows if r["search"] == "naive"]
    # The first naive run has no rate to predict from, so it runs; the rest are predicted over.
    assert naive[0]["skipped"] == "" and naive[0]["same_as_pruned"] == "True"
    assert all(r["skipped"].startswith("predicted ") for r in naive[1:])
    assert all(r["score"] == "" for r in naive[1:])
    assert "skipped: predicted" in (out / "exp1.md").read_text()


def test_exp2_compares_the_three_sets(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["experiment", "exp2", "--quick", "--quiet", "--out", str(out)]) == 0
    assert {"exp2.csv", "exp2.md", "exp2-seconds.png", "exp2-trees.png"} == {
        p.name for p in out.iterdir()
    }
    columns, rows = _csv(out / "exp2.csv")
    assert tuple(columns) == _exp2.COLUMNS
    assert [(r["env"], r["discretisation"]) for r in rows] == [
        (env, name) for env in _exp2.DEFAULT_ENVS for name in _exp2.DISCRETISATIONS
    ]
    for row in rows:
        spec = make(row["env"]).spec
        values = resolve_discretiser(row["actions"]).action_set(spec).values
        assert row["action_values"] == " ".join(repr(a) for a in values)
        assert 0 < int(row["episode_length"]) <= {"broccoli/mcc": 999}.get(row["env"], 99)
    # At six actions the three sets differ (at five they would coincide).
    assert len({r["action_values"] for r in rows if r["env"] == "broccoli/mcc"}) == 3
    assert "## broccoli/penc" in (out / "exp2.md").read_text()


def test_exp3_certificates_hold_and_the_verifier_rechecks_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["experiment", "exp3", "--quick", "--quiet", "--out", str(out)]) == 0
    columns, rows = _csv(out / "exp3.csv")
    assert tuple(columns) == _exp3.COLUMNS
    assert [r["env"] for r in rows] == list(_exp3.DEFAULT_ENVS)
    for row in rows:
        assert row["certificate_holds"] == "True" and row["verifier_ok"] == "True"
        assert float(row["score"]) >= float(row["sample_max_score"])
        assert (out / f"exp3-{row['env'].replace('/', '-')}.png").read_bytes().startswith(PNG)
        result_file = out / row["result_file"]
        capsys.readouterr()
        assert main(["verify", "theorem1", str(result_file)]) == 0
        # The file is what the verifier checks: a forged sample score is caught.
        document = json.loads(result_file.read_text())
        document["discretiser"]["samples"][0]["score"] = 1e9
        forged = tmp_path / "forged.json"
        forged.write_text(json.dumps(document))
        assert main(["verify", "theorem1", str(forged)]) == 1
    assert "certificate holds on every run" in (out / "exp3.md").read_text()


def test_exp3_reports_a_certificate_the_verifier_rejects(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real = _exp3.run_search

    def forged_final(*args: Any, **kwargs: Any) -> _runs.Run:
        found = real(*args, **kwargs)
        record = json.loads(json.dumps(found.result.discretiser))
        record["certificate"]["final_score"] = 1e9  # a lie the verifier must catch
        return dataclasses.replace(
            found, result=dataclasses.replace(found.result, discretiser=record)
        )

    monkeypatch.setattr(_exp3, "run_search", forged_final)
    out = tmp_path / "out"
    code = main(
        ["experiment", "exp3", "--quick", "--quiet", "--env", "broccoli/penc", "--out", str(out)]
    )
    assert code == 1
    assert "the verifier rejects the certificate" in capsys.readouterr().err
    _, rows = _csv(out / "exp3.csv")
    assert rows[0]["verifier_ok"] == "False"
    assert "certificate.final_score" in rows[0]["verifier_problems"]


def test_exp4_runs_the_td3_discretiser(tmp_path: Path) -> None:
    out = tmp_path / "out"
    env = "Pendulum-v1"
    code = main(["experiment", "exp4", "--quick", "--quiet", "--env", env, "--out", str(out)])
    assert code == 0
    columns, rows = _csv(out / "exp4.csv")
    assert tuple(columns) == _exp4.COLUMNS
    best, *sets = rows
    assert best["set"] == "best" and len(sets) == 2
    assert float(best["score"]) == max(float(r["score"]) for r in sets)
    assert (out / "exp4-scores.png").read_bytes().startswith(PNG)


def test_exp4_without_td3_in_the_registry_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delitem(DISCRETISERS, "td3")
    out = tmp_path / "out"
    code = main(
        ["experiment", "exp4", "--quick", "--quiet", "--env", "Pendulum-v1", "--out", str(out)]
    )
    assert code == 2
    assert "td3 discretiser not available" in capsys.readouterr().err
    assert not out.exists()


def test_compare_records_every_discretiser(tmp_path: Path) -> None:
    out = tmp_path / "out"
    env = "Pendulum-v1"
    code = main(["experiment", "compare", "--quick", "--quiet", "--env", env, "--out", str(out)])
    assert code == 0
    columns, rows = _csv(out / "compare.csv")
    assert tuple(columns) == _compare.COLUMNS
    specs = _compare.discretiser_specs(_compare.QUICK_ACTIONS, quick=True)
    assert [r["discretiser"] for r in rows] == list(specs)
    for row in rows:
        if row["discretiser"] not in DISCRETISERS:
            assert row["available"] == "False" and "not available" in row["note"]
            continue
        assert row["available"] == "True"
        assert float(row["build_seconds"]) >= 0 and float(row["seconds"]) >= 0
    static = [r for r in rows if r["discretiser"] in ("uniform", "geo-progression")]
    assert all(r["n_actions"] == str(_compare.QUICK_ACTIONS) for r in static)
    cheap = next(r for r in rows if r["discretiser"] == "cheap-trees")
    # Its build time is its sample searches, so it is more than a static set's.
    assert float(cheap["build_seconds"]) > float(static[0]["build_seconds"])


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["exp2", "--env", "nope"], "--env must be one of broccoli/mcc"),
        (["exp1", "--env", "Pendulum-v1"], "got 'Pendulum-v1'"),
        (["exp1", "--naive-cap", "0"], "--naive-cap must be > 0, got '0'"),
        (["exp1", "--naive-cap", "soon"], "--naive-cap must be a number, got 'soon'"),
        (["exp2", "--naive-cap", "5"], "--naive-cap applies to exp1 only, got it for 'exp2'"),
        (["exp9"], "invalid choice: 'exp9'"),
    ],
)
def test_bad_arguments_exit_2_and_write_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    out = tmp_path / "out"
    assert _exit_code(["experiment", *argv, "--quick", "--quiet", "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_out_must_be_a_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "file"
    out.write_text("keep")
    assert main(["experiment", "exp2", "--quick", "--quiet", "--out", str(out)]) == 2
    assert "--out must be a directory" in capsys.readouterr().err
    assert out.read_text() == "keep"


@pytest.mark.parametrize(
    ("error", "code"),
    [(SpecError("actions must name a discretiser, got 'x'"), 2), (SearchInterrupted(None), 130)],
)
def test_a_failure_midway_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, error: BaseException, code: int
) -> None:
    real = _exp2.run_search
    calls = []

    def failing(*args: Any, **kwargs: Any) -> _runs.Run:
        calls.append(args)
        if len(calls) == 2:
            raise error
        return real(*args, **kwargs)

    monkeypatch.setattr(_exp2, "run_search", failing)
    out = tmp_path / "out"
    assert main(["experiment", "exp2", "--quick", "--quiet", "--out", str(out)]) == code
    assert len(calls) == 2
    assert not out.exists()


def test_progress_names_each_search(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["experiment", "exp3", "--quick", "--env", "broccoli/cpc", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "broccoli/cpc cheap-trees:n=4,k=3,m=2,seed=0,round=2: sample 1/3" in err
    assert "final" in err and "trees (of at most" in err


def test_a_reused_out_keeps_no_file_of_an_earlier_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # What exp3 on broccoli/mcc left before this run on broccoli/cpc, beside the user's files.
    out = tmp_path / "out"
    out.mkdir()
    stale = ["exp3-broccoli-mcc.png", "exp3-broccoli-mcc-result.json"]
    kept = ["exp3-notes.txt", "exp1.csv", "exp1-broccoli-mcc.png"]
    for name in stale + kept:
        (out / name).write_text("earlier")
    assert main(["experiment", "exp3", "--quick", "--quiet", "--env", "broccoli/cpc",
                 "--out", str(out)]) == 0  # fmt: skip
    capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [*kept, "exp3.csv", "exp3.md", "exp3-broccoli-cpc.png", "exp3-broccoli-cpc-result.json"]
    )


def test_searching_discretisers_report_their_stages() -> None:
    setting = romanesco.experiments.PAPER_QUICK["broccoli/penc"]
    found = _runs.run_search(setting, "cheap-trees:n=2,k=2,m=1,seed=3", _runs.Hooks())
    assert [name for name, _ in found.stages] == ["sample 1/2", "sample 2/2", "final"]
    assert sum(t for _, t in found.stages) <= found.wall_seconds
    assert found.build_seconds >= found.stages[0][1]
    leaves = {n.action for n in found.result.tree.root.nodes() if isinstance(n, Leaf)}
    assert leaves <= set(found.result.config.actions.values)


def test_docstring_examples() -> None:
    failed, attempted = doctest.testmod(romanesco.experiments)
    assert attempted > 0 and failed == 0


def _exit_code(argv: list[str]) -> int | str | None:
    """main's return value, or the code argparse exits with."""
    try:
        return main(argv)
    except SystemExit as exit_:
        return exit_.code
