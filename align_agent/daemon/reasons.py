"""Why a push ends: every reason named once (docs/architecture.md, "The sequence").

:class:`AbortReason` are the reasons the daemon aborts a push for (ABORTING, then
FREE_FLIGHT) or hands it to FAULT; :class:`EndReason` the ways a push ends
normally.  Both are ``StrEnum``: a member equals its text, which is what the
push record (``end_reason``), the STATUSTEXT and the ground station carry.
"""

from __future__ import annotations

from enum import StrEnum


class AbortReason(StrEnum):
    FEET_STALE = "feet-stale"  # no valid foot frame within feet.stale_after
    FOOT_OVERLOAD = "foot-overload"  # a foot beyond its sensor's range (feet.max_force_n)
    SLIP = "slip"  # a touching foot travelled limits.slip_distance
    TILT = "tilt"  # the EE axis beyond the tilt limit (interlocks.tilt_limit)
    TILT_AWAY = "tilt-away"  # normal unknown: the EE axis turned limits.max_tilt_away_deg off the pivot's wedge
    TILT_RATE = "tilt-rate"  # rate about the released axes beyond limits.max_release_rate_deg_s
    TWIST = "twist"  # rotation about the EE axis beyond limits.max_twist_deg
    OVER_FORCE = "over-force"  # estimated force beyond limits.max_force
    CONTACT_LOST = "contact-lost"  # no foot for sequence.contact_lost_time while ALIGNED
    SATURATION = "saturation"  # a rotor at its limit for limits.saturation_time
    NO_CONTACT = "no-contact"  # nothing touched within approach.max_distance
    ALIGN_TIMEOUT = "align-timeout"  # not aligned within sequence.align_timeout
    REALIGN_TIMEOUT = "realign-timeout"  # alignment lost and not regained in sequence.realign_timeout
    RELEASE_STUCK = "release-stuck"  # a release that did not clear within sequence.release_timeout
    CONTACT_IN_HANDOVER = "contact-in-handover"  # a foot touched at zero force
    GCS_ABORT = "gcs-abort"  # the ground station's ABORT
    FC_STALE = "fc-stale"  # no flight-controller state within links.fc_stale_after (to FAULT)
    FC_STATE_INVALID = "fc-state-invalid"  # only rejected (non-finite) state samples (to FAULT)


class EndReason(StrEnum):
    RELEASE = "release"  # the ground station's RELEASE
    HOLD_COMPLETE = "hold-complete"  # the PUSH's hold time elapsed
    SIGTERM = "sigterm"  # the service is stopping: released first


NORMAL_ENDS = (None, EndReason.RELEASE, EndReason.HOLD_COMPLETE)
"""``end_reason`` values of a push that ended as asked (None: still running)."""
