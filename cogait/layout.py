"""Named layouts of packed float64 arrays: each array that crosses into a compiled kernel is declared once.

A :class:`Layout` lists an array's fields with their units. Packing, unpacking, column lookup and the
channel names of results, figures and recordings all come from it, and kernels index by name through
its :attr:`Layout.ix`, a named tuple of integers that numba folds into constants:

    DRIVE = Layout("drive", [("lead", "m"), ("frame_mount", "m"), ...])
    lead = p[DRIVE.ix.lead]            # inside an njit kernel: a constant index

so no index literal appears outside the declaration.
"""

from __future__ import annotations

import re
from collections import namedtuple
from collections.abc import Iterable, Mapping

import numpy as np

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


class Layout:
    """The fields of a packed 1-D array (or of an array's last axis): names in order, each with its unit."""

    def __init__(self, name: str, fields: Iterable[tuple[str, str]]):
        fields = tuple(fields)
        names = tuple(f[0] for f in fields)
        for n in names:
            if not _NAME.match(n):
                raise ValueError(f"layout {name}: field name {n!r}; allowed: lower-case identifiers")
        if len(set(names)) != len(names):
            raise ValueError(f"layout {name}: repeated field names")
        self.name = name
        self.names = names
        self.units = tuple(f[1] for f in fields)
        self.ix = namedtuple(f"{name.title().replace('_', '')}Index", names)(*range(len(names)))

    @classmethod
    def per_channel(cls, name: str, channels: Iterable[str], quantities: Iterable[tuple[str, str]],
                    head: Iterable[tuple[str, str]] = (), quantity_major: bool = False) -> Layout:
        """The layout of ``head`` then each quantity of each channel, named ``{channel}_{quantity}``; channel-major
        (all of one channel's quantities together) unless ``quantity_major``."""
        channels, quantities = tuple(channels), tuple(quantities)
        if quantity_major:
            body = [(f"{c}_{q}", u) for q, u in quantities for c in channels]
        else:
            body = [(f"{c}_{q}", u) for c in channels for q, u in quantities]
        return cls(name, [*head, *body])

    @property
    def size(self) -> int:
        """The number of fields: the packed array's length."""
        return len(self.names)

    def __len__(self) -> int:
        return len(self.names)

    def __repr__(self) -> str:
        return f"Layout({self.name!r}, {len(self)} fields)"

    def index(self, name: str) -> int:
        """The position of field ``name``."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"layout {self.name}: no field {name!r}; fields: {', '.join(self.names)}") from None

    def indices(self, names: Iterable[str]) -> list[int]:
        """The positions of several fields, in the order given."""
        return [self.index(n) for n in names]

    def unit(self, name: str) -> str:
        """The unit of field ``name`` ("" for a dimensionless one)."""
        return self.units[self.index(name)]

    def pack(self, values: Mapping[str, float] | None = None, **kwargs: float) -> np.ndarray:
        """A new array from every field's value, by name; a field left out or an unknown name is an error."""
        given = dict(values or {}, **kwargs)
        unknown = set(given) - set(self.names)
        missing = [n for n in self.names if n not in given]
        if unknown or missing:
            raise KeyError(f"layout {self.name}: unknown {sorted(unknown)}, missing {missing}")
        return np.array([float(given[n]) for n in self.names], dtype=np.float64)

    def unpack(self, array: np.ndarray) -> dict[str, float]:
        """{field: value} of a packed array of this layout's length."""
        a = np.asarray(array)
        self.check(a)
        return {n: float(a[i]) for i, n in enumerate(self.names)}

    def column(self, array: np.ndarray, name: str) -> np.ndarray:
        """The field ``name`` of the array's last axis (a view)."""
        return np.asarray(array)[..., self.index(name)]

    def columns(self, array: np.ndarray, names: Iterable[str]) -> np.ndarray:
        """Several fields of the array's last axis, in the order given (a copy)."""
        return np.asarray(array)[..., self.indices(names)]

    def check(self, array: np.ndarray) -> np.ndarray:
        """``array`` itself when its last axis has this layout's length, else ValueError."""
        if np.shape(array)[-1:] != (len(self),):
            raise ValueError(f"layout {self.name}: last axis of length {len(self)} expected, got shape "
                             f"{np.shape(array)}")
        return array

    def empty(self, *leading: int) -> np.ndarray:
        """A new uninitialised float64 array of shape (*leading, size)."""
        return np.empty((*leading, len(self)))

    def zeros(self, *leading: int) -> np.ndarray:
        """A new zeroed float64 array of shape (*leading, size)."""
        return np.zeros((*leading, len(self)))
