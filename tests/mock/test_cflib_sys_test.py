"""cflib's own system tests (the ``sys_test`` package installed with cflib 0.1.34) against the mock.

Run unmodified, from the installed package: the link latency/bandwidth tests of
``single_cf_grounded/test_link.py`` (their ``usb://0`` URI pointed at the mock) and the
memory-mapping and logging tests of ``swarm_test_rig`` (their rig of radio URIs replaced by
mock processes; "restarting" a device is a no-op: every mock is freshly started). Each mock runs
in its own process, as a Crazyflie is a separate device. The ground station's one cflib patch
for UDP (:func:`cfindi.link.cflib_compat.enlarge_udp_receive_buffer`, installed by ``cfindi.link.backend.init_drivers``) is
active, as in every cfindi process.
"""
from __future__ import annotations

import os
import sys
import unittest
from pathlib import Path

import pytest
import sys_test  # cflib's own system tests, shipped in the cflib distribution

from cfindi.link.backend import init_drivers
from cfindi.mock.process import MockProcess

SYS_TEST = Path(sys_test.__file__).parent


@pytest.fixture(scope="module")
def mocks():
    procs = [MockProcess(controller=0, seed=i, timeout=60.0) for i in range(3)]
    try:
        yield [p.uri for p in procs]
    finally:
        for p in procs:
            p.stop()


def _run(case_cls, names: list[str]) -> unittest.TestResult:
    suite = unittest.TestSuite(case_cls(n) for n in names)
    result = unittest.TextTestRunner(stream=sys.stderr, verbosity=2).run(suite)
    msgs = [f"{t}: {tb}" for t, tb in result.failures + result.errors]
    assert result.wasSuccessful() and result.testsRun == len(names), "\n".join(msgs)
    return result


def test_link_latency_and_bandwidth(mocks):
    init_drivers()
    sys.path.insert(0, str(SYS_TEST / "single_cf_grounded"))
    try:
        from test_link import TestLink  # sys_test/single_cf_grounded/test_link.py
    finally:
        sys.path.pop(0)

    class OnMock(TestLink):
        def setUp(self):
            super().setUp()
            self.usbUri = mocks[0]

    _run(OnMock, ["test_latency_usb_s4", "test_latency_usb_s28", "test_bandwidth_usb_s4",
                  "test_bandwidth_usb_s28"])


class _MockRig:
    """Stands in for sys_test's RigSupport (radio URIs + USB power switching)."""

    def __init__(self, uris: list[str]) -> None:
        self.all_uris = list(uris)

    def restart_devices(self, uris) -> None:
        """The mocks were started for this test module: nothing to power-cycle."""


def test_memory_mapping_and_logging(mocks, tmp_path, monkeypatch):
    init_drivers()
    monkeypatch.chdir(tmp_path)  # the tests keep cflib's TOC cache in ./cache
    from sys_test.swarm_test_rig.test_logging import TestLogging
    from sys_test.swarm_test_rig.test_memory_map import TestMemoryMapping

    class MemOnMock(TestMemoryMapping):
        def setUp(self):
            super().setUp()
            self.test_rig_support = _MockRig(mocks)

    class LogOnMock(TestLogging):
        def setUp(self):
            super().setUp()
            self.test_rig_support = _MockRig(mocks)

    _run(MemOnMock, ["test_memory_mapping_with_one_cf", "test_memory_mapping_with_all_cfs"])
    _run(LogOnMock, ["test_that_requested_logging_is_received_properly_from_one_cf",
                     "test_that_requested_logging_is_received_properly_from_all_cfs"])
    assert os.path.isdir(tmp_path / "cache")
