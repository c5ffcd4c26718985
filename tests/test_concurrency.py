"""Evaluation state belongs to Drake's Contexts: simulations of one diagram in two threads at
once, and closed loops built in worker processes from a pickled Scenario, give the same numbers
as the same runs done one after the other (to the last bit: the arithmetic is the same).

The threads are forced to interleave finely (sys.setswitchinterval(1e-6)): any scratch shared
between two Contexts (a MultibodyPlant context held by an object, a memo on an instance) would
be read and written by both and change the results.
"""

import pickle
import sys
import threading
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context

import numpy as np
import pytest

from mm_drake.scenarios.paper_example import PAPER_EXAMPLE
from mm_drake.scenarios.scenario import Scenario
from mm_drake.systems.closed_loop import Simulate

DURATION = 2.0
# Two different starts, so that a mix-up between the runs would show.
STARTS = [PAPER_EXAMPLE.q0, (0.8, -0.3, 1.5, 0.1, -0.4)]


def _Run(closed_loop, q0):
    return Simulate(closed_loop, DURATION, q0=q0, accuracy=1e-6)


def _AssertSame(a, b):
    for key, array in a.Arrays().items():
        np.testing.assert_array_equal(array, b.Arrays()[key], err_msg=key)
    assert a.stats["derivative_evaluations"] == b.stats["derivative_evaluations"]


def test_two_simulators_of_one_diagram_in_two_threads():
    closed_loop = replace(PAPER_EXAMPLE, duration=DURATION).Build()
    sequential = [_Run(closed_loop, q0) for q0 in STARTS]
    results = [None, None]
    errors = []

    def Worker(i):
        try:
            results[i] = _Run(closed_loop, STARTS[i])
        except BaseException as err:  # noqa: BLE001 - reported below
            errors.append(err)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=Worker, args=(i,)) for i in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    assert not errors, errors
    for got, expected in zip(results, sequential):
        _AssertSame(got, expected)


def _RunScenario(scenario):
    result = scenario.Run()
    return result.times, result.q, result.tau, result.lambda_, result.stats[
        "derivative_evaluations"]


def test_worker_processes_build_their_own_loops_from_a_pickled_scenario():
    scenarios = [replace(PAPER_EXAMPLE, duration=DURATION)]
    scenarios.append(Scenario(**{**scenarios[0].AsDict(), "q0": STARTS[1]}))
    assert pickle.loads(pickle.dumps(scenarios[0])) == scenarios[0]
    sequential = [_RunScenario(s) for s in scenarios]
    # The scenario's run is its closed loop simulated from its start: the same numbers.
    _AssertSame(scenarios[0].Run(), _Run(scenarios[0].Build(), STARTS[0]))
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        parallel = list(pool.map(_RunScenario, scenarios))
    for got, expected in zip(parallel, sequential):
        for a, b in zip(got, expected):
            np.testing.assert_array_equal(a, b)


def test_a_closed_loop_no_longer_used_is_garbage_collected():
    """Campaigns and notebooks build many closed loops: one that is no longer referenced must be
    freed. (Drake before ~1.38-1.5x keeps every Python LeafSystem alive itself, drake issue
    #22515: there, this test is skipped, after checking that a bare pydrake system shows it.)"""
    import gc
    import weakref

    from pydrake.systems.framework import LeafSystem

    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

    class Bare(LeafSystem):
        def __init__(self):
            super().__init__()
            self._u = self.DeclareVectorInputPort("u", 1)

    bare = weakref.ref(Bare())
    gc.collect()
    if bare() is not None:
        pytest.skip("this drake keeps every Python LeafSystem alive (drake issue #22515)")
    closed_loop = PAPER_EXAMPLE.Build()
    refs = [weakref.ref(s) for s in (closed_loop.diagram, closed_loop.plant,
                                     closed_loop.controller, closed_loop.source)]
    del closed_loop
    gc.collect()
    assert [r() is None for r in refs] == [True] * 4
