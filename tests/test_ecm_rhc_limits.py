"""The exact RHC's IPOPT work is limited by iterations, not CPU seconds: its decisions do not depend on the
machine's load."""

import numpy as np

from airsurv_opt.instances.library import open_ecm
from airsurv_opt.missions.ecm_tracking import EcmMission
from airsurv_opt.solve import rhc_ecm


def test_default_cap_is_iterations_only_and_decisions_repeat():
    assert rhc_ecm.IPOPT_MAX_CPU_S is None and rhc_ecm.IPOPT_MAX_ITER == 20
    dm = rhc_ecm.ExactDecisionMaker()
    assert dm.ipopt_max_cpu_s is None
    m = EcmMission(open_ecm("4.6.1"), 3)
    for t in range(1, 4):
        m.scan(t, True)
    prob = m.problem(3)
    a, b = dm(prob, np.random.default_rng(0)), dm(prob, np.random.default_rng(0))
    np.testing.assert_array_equal(a.decision.bank, b.decision.bank)
    np.testing.assert_array_equal(a.decision.fpa, b.decision.fpa)
    np.testing.assert_array_equal(a.decision.mode, b.decision.mode)
    assert a.objective == b.objective
