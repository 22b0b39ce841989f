"""The Theorem 1 check on certificates assembled from real searches, true and false."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import pytest

from romanesco import synthesise
from romanesco.cli import main
from romanesco.errors import ResultFormatError, SpecError
from romanesco.search import Result
from romanesco.tree import Leaf
from romanesco.verify import check_theorem1, read_theorem1

from ..tree.strategies import exactly

SETTINGS: dict[str, Any] = dict(
    depth=1, grid="count:3", initial_states="list:-0.5,0;-0.4,0", horizon=300
)
# Two cheap searches whose top trees use -1, 0.5 and -0.5, 1; the final search has all four.
SAMPLE_ACTIONS = ([-1.0, 0.5], [-0.5, 1.0])
FINAL_ACTIONS = [-1.0, -0.5, 0.5, 1.0]


def _sample(result: Result, actions: list[float]) -> dict[str, Any]:
    return {"actions": actions, "tree": result.tree.to_json(), "score": result.score}


@pytest.fixture(scope="module")
def honest() -> dict[str, Any]:
    """A true certificate, as the cheap-trees discretiser would write it."""
    samples = [
        _sample(synthesise("broccoli/mcc", actions=a, **SETTINGS), a) for a in SAMPLE_ACTIONS
    ]
    final = synthesise("broccoli/mcc", actions=FINAL_ACTIONS, **SETTINGS)
    data = final.to_json()
    best = max(sample["score"] for sample in samples)
    assert final.goal and final.score > best  # the fixture is the case the theorem promises
    data["discretiser"] = {
        "samples": samples,
        "certificate": {
            "best_sample_score": best,
            "final_score": final.score,
            "precondition_holds": True,
            "holds": True,
        },
    }
    return data


def check(data: dict[str, Any]) -> Any:
    return check_theorem1(Result.from_json(data), data["discretiser"])


def test_a_true_certificate_is_accepted(honest: dict[str, Any]) -> None:
    result = check(honest)
    assert result.ok and result.holds and result.precondition_holds
    assert result.problems == ()
    assert [s.score for s in result.samples] == [
        s["score"] for s in honest["discretiser"]["samples"]
    ]
    assert all(s.score_matches and s.goal and not s.outside for s in result.samples)
    assert result.final_score == honest["score"]


def test_a_wrong_sample_score_is_caught(honest: dict[str, Any]) -> None:
    data = copy.deepcopy(honest)
    recorded = data["discretiser"]["samples"][1]["score"]
    data["discretiser"]["samples"][1]["score"] = math.nextafter(recorded, math.inf)  # one ulp
    result = check(data)
    assert not result.ok
    assert result.problems == (
        f"$.discretiser.samples[1].score: recorded {math.nextafter(recorded, math.inf)!r}, "
        f"but the tree scores {recorded!r} in the final configuration",
    )


def test_a_sample_using_an_action_outside_the_final_set_breaks_the_precondition(
    honest: dict[str, Any],
) -> None:
    data = copy.deepcopy(honest)
    outsider = synthesise("broccoli/mcc", actions=[-0.25, 0.25], **SETTINGS)
    assert outsider.tree.root == Leaf(-0.25)
    data["discretiser"]["samples"].append(_sample(outsider, [-0.25, 0.25]))
    result = check(data)
    assert not result.ok and not result.precondition_holds and not result.holds
    assert result.samples[2].outside == ("action -0.25 is not in the final action set",)
    assert result.samples[2].score_matches  # the score itself is right
    assert result.problems == (
        "$.discretiser.certificate.precondition_holds: recorded true, computed false",
        "$.discretiser.certificate.holds: recorded true, computed false",
    )
    # Recording the failure honestly still fails the check: the theorem does not hold.
    data["discretiser"]["certificate"].update(precondition_holds=False, holds=False)
    result = check(data)
    assert result.problems == () and not result.ok


def test_only_the_top_samples_must_lie_in_the_final_space(honest: dict[str, Any]) -> None:
    data = copy.deepcopy(honest)
    outsider = synthesise("broccoli/mcc", actions=[-0.25, 0.25], **SETTINGS)
    data["discretiser"]["samples"].append(_sample(outsider, [-0.25, 0.25]))
    data["discretiser"]["top"] = [0, 1]
    result = check(data)
    assert result.ok and result.precondition_holds
    assert result.samples[2].outside and not result.samples[2].top  # outside, not a top tree
    assert [s.top for s in result.samples] == [True, True, False]
    # Naming it a top tree breaks the precondition again.
    data["discretiser"]["top"] = [2, 0]
    result = check(data)
    assert not result.precondition_holds and not result.ok
    # Every sample's score is re-checked, top or not.
    data["discretiser"]["top"] = [0, 1]
    data["discretiser"]["samples"][2]["score"] = math.nextafter(outsider.score, math.inf)
    assert check(data).problems[0].startswith("$.discretiser.samples[2].score: recorded")


def test_a_tree_too_deep_or_off_the_grid_is_outside_the_final_space(
    honest: dict[str, Any],
) -> None:
    data = copy.deepcopy(honest)
    tree = data["discretiser"]["samples"][0]["tree"]
    tree["root"] = {"feature": 1, "threshold": 0.01, "le": tree["root"], "gt": {"action": 1.0}}
    result = check(data)
    assert result.samples[0].outside == (
        "threshold 0.01 of feature 1 is not in the final grid",
        "depth 2 exceeds the final depth 1",
        "size 2 exceeds the final max_nodes 1",
    )
    assert not result.precondition_holds


def test_a_sample_tree_using_an_action_outside_its_own_set_is_caught(
    honest: dict[str, Any],
) -> None:
    data = copy.deepcopy(honest)
    data["discretiser"]["samples"][0]["actions"] = [-1.0, 1.0]
    assert check(data).problems == (
        "$.discretiser.samples[0].tree: action 0.5 is not in the sample's own action set",
    )


def test_a_final_score_below_the_best_sample_is_caught(honest: dict[str, Any]) -> None:
    # The final tree replaced by a worse tree of the final space, its score recorded truly.
    data = copy.deepcopy(honest)
    single = synthesise("broccoli/mcc", actions=[-0.5], **SETTINGS)
    assert single.tree.root == Leaf(-0.5)
    assert single.score < max(s["score"] for s in data["discretiser"]["samples"])
    data.update(
        tree=single.tree.to_json(), score=single.score, goal=single.goal,
        returns=list(single.returns), reached_goal=list(single.reached_goal),
    )  # fmt: skip
    data["discretiser"]["certificate"]["final_score"] = single.score
    result = check(data)
    assert result.precondition_holds and not result.holds and not result.ok
    assert result.final_score == single.score
    assert result.problems == ("$.discretiser.certificate.holds: recorded true, computed false",)


def test_a_tampered_holds_flag_is_caught(honest: dict[str, Any]) -> None:
    data = copy.deepcopy(honest)
    data["discretiser"]["certificate"]["holds"] = False
    result = check(data)
    assert result.holds and not result.ok
    assert result.problems == ("$.discretiser.certificate.holds: recorded false, computed true",)


def test_tampered_certificate_scores_and_final_score_are_caught(honest: dict[str, Any]) -> None:
    data = copy.deepcopy(honest)
    certificate = data["discretiser"]["certificate"]
    certificate["best_sample_score"] = 0.0
    data["score"] = certificate["final_score"] = 1000.0
    # The returns edited too: a score that is not their aggregate is refused on reading.
    data["returns"] = [1000.0] * len(data["returns"])
    problems = check(data).problems
    assert problems[0].startswith(
        "$.score: recorded 1000.0 (goal True), but the final tree scores "
    )
    assert problems[1] == (
        "$.discretiser.certificate.best_sample_score: recorded 0.0, "
        f"computed {max(s['score'] for s in data['discretiser']['samples'])!r}"
    )
    assert problems[2].startswith(
        "$.discretiser.certificate.final_score: recorded 1000.0, computed "
    )
    alone = copy.deepcopy(honest)
    alone["score"] = 1000.0
    with pytest.raises(ResultFormatError, match=r"^result: \$\.score: expected the min of the "):
        check(alone)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda d: d.pop("samples"),
            "$.discretiser: expected the key 'samples', got an object without it",
        ),
        (
            lambda d: d["samples"].clear(),
            "$.discretiser.samples: expected a non-empty list, got 0 items",
        ),
        (
            lambda d: d["samples"][1].update(score=[1]),
            "$.discretiser.samples[1].score: expected a number, 'nan', 'inf' or '-inf', got [1]",
        ),
        (
            lambda d: d["samples"][0].update(actions=[1.0, "x"]),
            "$.discretiser.samples[0].actions[1]: expected a finite number, got 'x'",
        ),
        (
            lambda d: (
                d["samples"][0]["tree"].update(features=["position", "velocity", "extra"]),
                d["samples"][0]["tree"]["root"].update(feature=2),
            ),
            "$.discretiser.samples[0].tree: reads feature 2, but broccoli/mcc has 2 features",
        ),
        (
            lambda d: d.update(top=[]),
            "$.discretiser.top: expected a non-empty list, got 0 items",
        ),
        (
            lambda d: d.update(top=[0, 2]),
            "$.discretiser.top[1]: expected a sample index in 0..1, got 2",
        ),
        (
            lambda d: d.update(top=[True]),
            "$.discretiser.top[0]: expected an integer >= 0, got True",
        ),
        (
            lambda d: d.update(top=[1, 1]),
            "$.discretiser.top: expected distinct sample indices, got [1, 1]",
        ),
        (lambda d: d.update(top="0"), "$.discretiser.top: expected a non-empty list, got '0'"),
        (
            lambda d: d["certificate"].update(holds="yes"),
            "$.discretiser.certificate.holds: expected true or false, got 'yes'",
        ),
    ],
)
def test_a_malformed_record_is_refused_naming_its_path(
    honest: dict[str, Any], edit: Any, message: str
) -> None:
    data = copy.deepcopy(honest)
    edit(data["discretiser"])
    with pytest.raises(SpecError, match=exactly(message)):
        check(data)


def test_command_exit_codes(
    honest: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "result.json"
    path.write_text(json.dumps(honest))
    assert main(["verify", "theorem1", str(path)]) == 0
    out = capsys.readouterr().out
    assert "theorem 1 holds:    true" in out and out.endswith("certificate checked\n")
    honest_holds = copy.deepcopy(honest)
    honest_holds["discretiser"]["certificate"]["holds"] = False
    path.write_text(json.dumps(honest_holds))
    assert main(["verify", "theorem1", str(path)]) == 1
    assert "FAILED: $.discretiser.certificate.holds: recorded false" in capsys.readouterr().out
    plain = {key: value for key, value in honest.items() if key != "discretiser"}
    path.write_text(json.dumps(plain))
    assert main(["verify", "theorem1", str(path)]) == 2
    assert "has no Theorem 1 certificate" in capsys.readouterr().err
    assert main(["verify", "theorem1", str(tmp_path / "missing.json")]) == 2
    assert "cannot be read" in capsys.readouterr().err


def test_read_theorem1_names_a_file_that_is_not_json(tmp_path: Path) -> None:
    path = tmp_path / "result.json"
    path.write_text("{")
    with pytest.raises(
        ResultFormatError, match=f"^result {str(path)!r}: \\$: expected JSON text, got a syntax "
    ):
        read_theorem1(str(path))


def test_a_top_list_that_leaves_out_a_better_sample_is_caught(honest: dict[str, Any]) -> None:
    data = copy.deepcopy(honest)
    scores = [sample["score"] for sample in data["discretiser"]["samples"]]
    assert scores[0] != scores[1]  # the fixture's two samples rank strictly
    better_index = scores.index(max(scores))
    data["discretiser"]["top"] = [better_index]
    assert check(data).problems == ()
    data["discretiser"]["top"] = [1 - better_index]
    assert check(data).problems == (
        f"$.discretiser.top: recorded [{1 - better_index}], but the 1 best samples "
        f"(goal, then score, ties by order) are [{better_index}]",
    )
