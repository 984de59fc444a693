"""One exception hierarchy for cogait.

Every error raised for a user's input names the field, the value received, what is allowed and the
unit, so the CLI can print it as one line and exit with code 2.
"""

from __future__ import annotations

import math


class CogaitError(Exception):
    """Root of all cogait errors."""


class ConfigError(CogaitError, ValueError):
    """A parameter, option or file field is outside what is allowed."""

    def __init__(self, field: str, value: object, allowed: str, unit: str = ""):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.unit = unit
        unit_text = f" [{unit}]" if unit else ""
        super().__init__(f"{field}: got {value!r}; allowed: {allowed}{unit_text}")


class UnknownFieldError(ConfigError):
    """A key that names no field: ``<field>: no such field; allowed: one of ...`` (the key is the field; its value
    says nothing)."""

    def __init__(self, field: str, allowed: str):
        super().__init__(field, field, allowed)
        Exception.__init__(self, f"{field}: no such field; allowed: {allowed}")


class ModelError(CogaitError):
    """A model was evaluated outside its domain (e.g. a singular inertia matrix)."""


class InfeasibleError(CogaitError):
    """An optimisation or synthesis problem has no solution."""


class SafetyStop(CogaitError):
    """A safety limit was reached; the device must stop."""


def check_finite(field: str, value: float, unit: str = "") -> float:
    """Return ``float(value)``, or raise ConfigError when it is NaN or infinite."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(field, value, "a finite number", unit) from None
    if not math.isfinite(x):
        raise ConfigError(field, value, "a finite number", unit)
    return x


def check_range(field: str, value: float, low: float, high: float, unit: str = "",
                low_open: bool = False) -> float:
    """Return ``value`` when finite and inside [low, high] (or (low, high] when low_open)."""
    x = check_finite(field, value, unit)
    below = x <= low if low_open else x < low
    if below or x > high:
        bracket = "(" if low_open else "["
        raise ConfigError(field, value, f"{bracket}{low:g}, {high:g}]", unit)
    return x


def check_positive(field: str, value: float, unit: str = "") -> float:
    """Return ``value`` when finite and strictly positive."""
    x = check_finite(field, value, unit)
    if x <= 0.0:
        raise ConfigError(field, value, "> 0", unit)
    return x


def check_nonnegative(field: str, value: float, unit: str = "") -> float:
    """Return ``value`` when finite and >= 0."""
    x = check_finite(field, value, unit)
    if x < 0.0:
        raise ConfigError(field, value, ">= 0", unit)
    return x


def check_choice(field: str, value: str, choices: tuple[str, ...]) -> str:
    """Return ``value`` when it is one of ``choices``."""
    if value not in choices:
        raise ConfigError(field, value, "one of " + ", ".join(choices))
    return value


def check_integer(field: str, value, low: int, high: int, unit: str = "") -> int:
    """Return ``value`` when it is an integer (not a bool) inside [low, high]."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(field, value, f"an integer in [{low}, {high}]", unit)
    return value
