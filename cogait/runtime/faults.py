"""The runtime's faults: each with a code, a priority after IEC 60601-1-8's alarm classes, what it does, a time
stamp and a log entry.

Every fault acts; none only logs. A high-priority fault sends the device to its safe state (for the Lokomat: the
drives hold a compliant posture, then brake) and latches until the operator resets it; a medium-priority fault
makes the session compliant or stops the adaptation; a low-priority one corrects what it found (an adaptation
step clipped into the therapist's range) and says so.
"""

from __future__ import annotations

import enum
import logging
from dataclasses import asdict, dataclass

LOG = logging.getLogger("cogait.runtime")


class Priority(enum.IntEnum):
    """IEC 60601-1-8's alarm priorities: high needs immediate response, medium prompt, low awareness."""

    LOW = 1
    MEDIUM = 2
    HIGH = 3


class Action(enum.Enum):
    """What a fault does to the session."""

    SAFE_STATE = "safe state (compliant hold, then brake), latched until reset"
    BRAKE = "brake at once, latched until reset"
    COMPLIANT = "compliant mode for a while, then walking again"
    CONTROLLED_STOP = "a controlled stop (compliant hold, then brake), not latched"
    STOP_ADAPTATION = "adaptation off, the last reference kept"
    CLIP = "the adaptation's step clipped into the therapist's range"
    LATER = "applied from the next stride"
    ALARM = "an alarm on the page while the condition lasts"


@dataclass(frozen=True)
class FaultCode:
    """One kind of fault."""

    code: str
    priority: Priority
    action: Action
    meaning: str


_CODES = [
    FaultCode("ESTOP", Priority.HIGH, Action.SAFE_STATE, "emergency stop from the dashboard or the API"),
    FaultCode("ROM_EXCEEDED", Priority.HIGH, Action.SAFE_STATE,
              "a joint angle left the patient's range of motion"),
    FaultCode("VELOCITY_LIMIT", Priority.HIGH, Action.SAFE_STATE, "a joint velocity exceeded its cap"),
    FaultCode("TORQUE_LIMIT", Priority.HIGH, Action.SAFE_STATE, "a drive torque exceeded its cap"),
    FaultCode("INTERACTION_TORQUE", Priority.MEDIUM, Action.COMPLIANT,
              "the interaction torque exceeded its limit (a spasm or strong resistance)"),
    FaultCode("INTERACTION_PERSISTS", Priority.HIGH, Action.SAFE_STATE,
              "the interaction torque exceeded its limit again soon after a compliant spell"),
    FaultCode("SENSOR_STALE", Priority.HIGH, Action.SAFE_STATE,
              "the sensors' reading was lost or late (behind the device's newest) for 3 cycles"),
    FaultCode("SENSOR_FROZEN", Priority.HIGH, Action.SAFE_STATE, "a sensor repeated its exact reading for 3 cycles"),
    FaultCode("SENSOR_NAN", Priority.HIGH, Action.SAFE_STATE, "a sensor read NaN or infinity for 3 cycles"),
    FaultCode("SENSOR_RANGE", Priority.HIGH, Action.SAFE_STATE,
              "a sensor read outside its physical range for 3 cycles"),
    FaultCode("DEVICE_ERROR", Priority.HIGH, Action.BRAKE, "the device (or its controller) raised an error"),
    FaultCode("LOOP_DEADLINE", Priority.HIGH, Action.SAFE_STATE, "the loop missed its deadline on 10 cycles in a row"),
    FaultCode("LOOP_STALL", Priority.HIGH, Action.BRAKE,
              "the loop was silent for longer than its stall limit (30 ms by default), a single long stall included"),
    FaultCode("LOOP_GONE", Priority.HIGH, Action.BRAKE,
              "the loop process ended (killed or crashed): the drives' watchdog braked, every command but status "
              "is refused"),
    FaultCode("DRIVE_WATCHDOG", Priority.HIGH, Action.BRAKE,
              "the drives got no fresh command for their watchdog time: torque off, brakes on, as a drive's "
              "amplifier does by itself"),
    FaultCode("SERVER_LOST", Priority.HIGH, Action.SAFE_STATE,
              "the server's heartbeat stopped for longer than its timeout (1 s by default) while walking"),
    FaultCode("TRACKING_ERROR", Priority.HIGH, Action.SAFE_STATE,
              "a joint stayed further from the reference the drives follow than its tracking limit"),
    FaultCode("RECORDING_FAILED", Priority.MEDIUM, Action.CONTROLLED_STOP,
              "the session's recording failed (a full or failed disk): the walk stops, the page says why"),
    FaultCode("NO_OPERATOR", Priority.MEDIUM, Action.ALARM,
              "no dashboard has been connected for 5 s while walking (with --deadman S: a controlled stop after "
              "S s)"),
    FaultCode("ADAPTATION_ERROR", Priority.MEDIUM, Action.STOP_ADAPTATION,
              "the adaptation law raised an error or gave a non-finite reference"),
    FaultCode("ADAPTATION_STALLED", Priority.MEDIUM, Action.STOP_ADAPTATION,
              "the adaptation worker gave no answer for 2 strides, or died"),
    FaultCode("ADAPTATION_LATE", Priority.LOW, Action.LATER,
              "the adaptation's result came more than a stride late"),
    FaultCode("ADAPTATION_BOUND", Priority.LOW, Action.CLIP,
              "the adaptation asked for a parameter outside the therapist's range or a larger step than allowed"),
]

#: every fault code by name
CODES: dict[str, FaultCode] = {c.code: c for c in _CODES}


@dataclass(frozen=True)
class Fault:
    """One fault that happened: its code, when (session time [s] and cycle) and what was seen."""

    code: str
    time_s: float
    cycle: int
    detail: str

    @property
    def kind(self) -> FaultCode:
        return CODES[self.code]

    def to_dict(self) -> dict:
        kind = self.kind
        return asdict(self) | {"priority": kind.priority.name.lower(), "action": kind.action.value}


def fault_table_markdown() -> str:
    """The fault table as the README shows it."""
    lines = ["| code | priority | action | meaning |", "|---|---|---|---|"]
    lines += [f"| `{c.code}` | {c.priority.name.lower()} | {c.action.value} | {c.meaning} |" for c in _CODES]
    return "\n".join(lines)


class FaultLog:
    """The session's faults in order, each also logged (logging's level by priority)."""

    _LEVELS = {Priority.HIGH: logging.ERROR, Priority.MEDIUM: logging.WARNING, Priority.LOW: logging.INFO}

    def __init__(self, on_fault=None):
        self.faults: list[Fault] = []
        self.on_fault = on_fault  # called with each new fault (the loop process sends it to the server)

    def raise_fault(self, code: str, time_s: float, cycle: int, detail: str) -> Fault:
        fault = Fault(code, time_s, cycle, detail)
        self.faults.append(fault)
        LOG.log(self._LEVELS[fault.kind.priority], "fault %s at %.3f s (cycle %d): %s", code, time_s, cycle, detail)
        if self.on_fault is not None:
            self.on_fault(fault)
        return fault
