"""The loop and the server watching each other through shared memory, and the simulated drives' watchdog.

A real drive's amplifier has a communication watchdog of its own (EtherCAT/CiA 402: no fresh command within its
time, and it takes the torque off and engages the brake): it works when the computer that commands it has
stopped, crashed or been killed. The simulated drives' watchdog therefore runs where a real one does, outside the
loop's process: :class:`DriveWatchdog` is a thread of the server's that watches the loop's command counter in the
shared block's loop link and, when it stops moving while the drives are enabled for longer than the device's
``watchdog_s``, or when the loop's process has ended, sets the drives' torque-off and brake state in the server
link. The simulated drives (in the loop's process, :class:`DriveLink`) read it before each period and brake.

The same thread is the server's heartbeat, which the loop watches (a server silent for longer than its timeout
while walking is a controlled stop and a latched SERVER_LOST), and reads the loop's heartbeat, whose age the
status shows.
"""

from __future__ import annotations

import threading
import time

from cogait.runtime.shared import LOOP_LINK, SERVER_LINK, SharedState

#: how often the server's watchdog thread looks [s]
WATCH_EVERY_S = 0.002


class DriveLink:
    """The loop's side of the drives' watchdog: what a device's ``arm_watchdog`` gets (``tripped``: the drives'
    torque is off and their brakes on)."""

    def __init__(self, shared: SharedState):
        self._server = shared.server_link

    def fed(self) -> None:
        """A command was written (the loop publishes the session's count every cycle)."""

    @property
    def tripped(self) -> bool:
        return bool(self._server[SERVER_LINK.ix.drive_tripped] != 0.0)


class DriveWatchdog:
    """The server's side: its heartbeat, the loop's heartbeat's age and the simulated drives' watchdog over
    ``shared``, for a loop process ``process`` whose device cuts its drives after ``watchdog_s`` [s] without a
    fresh command. ``on_trip(silent_s)`` is called once per trip, ``on_loop_gone(exit_code)`` once when the
    loop's process has ended (the drives are cut first)."""

    def __init__(self, shared: SharedState, process, watchdog_s: float, on_trip=None, on_loop_gone=None):
        self.shared = shared
        self.process = process
        self.watchdog_s = watchdog_s
        self.on_trip, self.on_loop_gone = on_trip, on_loop_gone
        self.loop_gone = False
        self._heartbeat_seen = -1.0
        self._heartbeat_at = time.monotonic()
        self._commands_seen = -1.0
        self._commands_at = time.monotonic()
        self._paused_until = 0.0
        self._exit_expected = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="cogait-watchdog")
        self._thread.start()

    @property
    def heartbeat_age_s(self) -> float:
        """How long ago the loop's heartbeat last moved [s]."""
        return time.monotonic() - self._heartbeat_at

    @property
    def tripped(self) -> bool:
        return bool(self.shared.server_link[SERVER_LINK.ix.drive_tripped] != 0.0)

    def release(self) -> None:
        """The operator's reset, once the session is braked: the drives may be enabled again."""
        self.shared.server_link[SERVER_LINK.ix.drive_tripped] = 0.0

    def expect_exit(self) -> None:
        """The server is ending the loop (its quit): the end that follows is no LOOP_GONE."""
        self._exit_expected = True

    def trip_now(self) -> None:
        """Fault injection: trip as if the commands had stopped."""
        self._trip(0.0)

    def silence(self, seconds: float) -> None:
        """Stop the server's heartbeat for ``seconds`` (a rehearsal of a stalled server: fault injection)."""
        self._paused_until = time.monotonic() + seconds

    def _run(self) -> None:
        link, server = self.shared.loop_link, self.shared.server_link
        while not self._stop.wait(WATCH_EVERY_S):
            now = time.monotonic()
            if now >= self._paused_until:
                server[SERVER_LINK.ix.heartbeat] += 1.0
            heartbeat, commands = link[LOOP_LINK.ix.heartbeat], link[LOOP_LINK.ix.commands]
            if heartbeat != self._heartbeat_seen:
                self._heartbeat_seen, self._heartbeat_at = heartbeat, now
            if commands != self._commands_seen or link[LOOP_LINK.ix.drives_on] == 0.0:
                self._commands_seen, self._commands_at = commands, now
            if not self.process.is_alive():
                self._trip(now - self._commands_at)
                self.loop_gone = True
                if self.on_loop_gone is not None and not self._exit_expected:
                    self.on_loop_gone(self.process.exitcode)
                return
            if now - self._commands_at > self.watchdog_s and not self.tripped:
                self._trip(now - self._commands_at)

    def _trip(self, silent_s: float) -> None:
        server = self.shared.server_link
        server[SERVER_LINK.ix.drive_silent_s] = silent_s
        server[SERVER_LINK.ix.drive_tripped] = 1.0
        if self.on_trip is not None:
            self.on_trip(silent_s)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
