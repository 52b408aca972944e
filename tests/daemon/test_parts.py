"""The daemon's parts are declared once: every output mode the config accepts has its
module in the registry, and every housekeeping job named runs."""

from align_agent.config.model import FC_OUTPUTS
from align_agent.daemon.housekeeping import JOBS, Housekeeping
from align_agent.daemon.outputs import OUTPUTS


def test_every_output_mode_the_config_names_is_in_the_registry_and_no_other():
    assert set(OUTPUTS) == set(FC_OUTPUTS)
    for mode in OUTPUTS.values():
        assert callable(getattr(mode, "send", None)), mode


def test_every_housekeeping_job_is_a_method_run_in_its_order(tmp_path):
    ran = []

    class Probe(Housekeeping):
        pass

    for name in JOBS:
        setattr(Probe, name, lambda self, now, name=name: ran.append((name, now)))
    h = Probe(object(), tmp_path)
    h.run(7.0)
    assert ran == [(name, 7.0) for name in JOBS]
    assert len(set(JOBS)) == len(JOBS)
