"""Every reason a push ends for is declared once, in align_agent.daemon.reasons, and the
harness, its fault table and the README use those names."""

import re
from pathlib import Path

from align_agent.daemon.reasons import NORMAL_ENDS, AbortReason, EndReason
from align_agent.daemon.state_machine import ABORT_TRIGGERS
from hil.faults import KINDS

README = (Path(__file__).resolve().parents[2] / "README.md").read_text()
HARNESS_ONLY = {"tolerated", "daemon-killed"}  # the fault table's own verdicts, not daemon reasons


def test_every_abort_reason_is_in_the_readme():
    missing = [r.value for r in AbortReason if f"`{r.value}`" not in README]
    assert not missing, missing


def test_the_fault_table_names_only_declared_reasons():
    declared = {r.value for r in AbortReason} | {r.value for r in EndReason} | HARNESS_ONLY
    assert {k.reason for k in KINDS.values() if k.reason} <= declared


def test_the_triggers_are_named_after_their_reasons_in_priority_order():
    names = [re.sub("^_", "", f.__name__).replace("_", "-") for f in ABORT_TRIGGERS]
    assert names == [
        "feet-stale",
        "foot-overload",
        "slip",
        "tilt",
        "tilt-away",
        "tilt-rate",
        "twist",
        "over-force",
        "contact-lost",
    ]
    assert all(n in {r.value for r in AbortReason} for n in names)


def test_a_reason_equals_its_text_as_the_push_record_carries_it():
    assert AbortReason.TILT == "tilt" and f"{AbortReason.GCS_ABORT}" == "gcs-abort"
    assert "release" in NORMAL_ENDS and None in NORMAL_ENDS and "tilt" not in NORMAL_ENDS
