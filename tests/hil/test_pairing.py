"""hil.pairing holds two campaigns of the same draws to each other, run by run."""

import json

import pytest

from hil.pairing import markdown, paired


def _campaign(d, digest, rows):
    d.mkdir()
    (d / "campaign.json").write_text(json.dumps({"digest": digest}))
    (d / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return d


def _row(i, cls, pivot, status="ok", reason=None):
    return {
        "index": i,
        "status": status,
        "class": cls,
        "pivot_s": pivot,
        "abort_reason": reason,
        "condition1_ok": True,
        "condition2_ok": i % 2 == 0,
    }


def test_classes_are_paired_by_index_and_every_disagreement_listed(tmp_path):
    a = _campaign(
        tmp_path / "a",
        "x",
        [
            _row(0, "aligned", 1.0),
            _row(1, "aborted", None, reason="tilt"),
            _row(2, "aligned", 2.0),
            _row(3, "aligned", 1.0, status="timeout"),
        ],
    )
    b = _campaign(
        tmp_path / "b",
        "x",
        [_row(2, "aligned", 2.5), _row(1, "aligned", 3.0), _row(0, "aligned", 1.5), _row(3, "aligned", 1.0)],
    )
    p = paired(a, b)
    assert p["runs"] == 3 and p["agree"] == 2  # run 3 timed out in a: not compared
    assert p["confusion"]["aborted"]["aligned"] == 1 and p["confusion"]["aligned"]["aligned"] == 2
    assert p["differ"] == [
        {"index": 1, "a": "aborted", "b": "aligned", "a_reason": "tilt", "b_reason": None, "predicted_safe": False}
    ]
    k = p["keys"]["pivot_s"]
    assert k["n"] == 2 and k["mean_b_minus_a"] == pytest.approx(0.5) and k["ci95"] == pytest.approx([0.5, 0.5])
    text = markdown(p)
    assert "2 of 3 runs in the same class" in text and "| 1 | no | aborted (tilt) | aligned |" in text


def test_campaigns_of_other_draws_are_refused(tmp_path):
    a = _campaign(tmp_path / "a", "x", [_row(0, "aligned", 1.0)])
    b = _campaign(tmp_path / "b", "y", [_row(0, "aligned", 1.0)])
    with pytest.raises(ValueError, match="not the same campaign"):
        paired(a, b)
