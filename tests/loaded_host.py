"""Loop options for the tests that run the real loop process but are not about stalls: the suite shares this
2-core host with its own browser, servers and compilers, under which the loop's process goes silent for 31-81 ms
at times (measured during a full run), beyond the 30 ms a quiet host's stall limit allows and the 50 ms of the
simulated drives' watchdog; either would stop the walk that the test is about. The stall tests themselves keep the
limits of cogait serve."""

from __future__ import annotations

from cogait.runtime.process import LoopOptions

#: a stall limit above what the loaded test host does by itself [ms], and the drives' watchdog above it [s]
TOLERANT_STALL_MS = 250.0
TOLERANT_WATCHDOG_S = 0.4
#: the server's heartbeat timeout [s]: the test process's threads were once starved for a whole second
TOLERANT_SERVER_TIMEOUT_S = 5.0


def tolerant(**options) -> LoopOptions:
    """LoopOptions with the stall limit, the drives' watchdog and the server's timeout of a loaded host (and
    ``options``)."""
    return LoopOptions(stall_ms=TOLERANT_STALL_MS, drive_watchdog_s=TOLERANT_WATCHDOG_S,
                       server_timeout_s=TOLERANT_SERVER_TIMEOUT_S, **options)
