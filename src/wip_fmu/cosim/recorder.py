"""The recorder: one row per recorded point of the bound system's outputs and sources, into
:class:`~.row_store.Rows`; String outputs by their changes."""

from __future__ import annotations

import ctypes
from typing import Any

from .row_store import Rows
from .values import from_c
from .wiring import Wiring


class Recorder:
    """Columns ``time``, then each component's recorded outputs (in ``wiring.order``, each FMU's
    own order), then the sources' inputs. Each run of outputs of one kind is read from its array
    in one go."""

    def __init__(self, wiring: Wiring) -> None:
        system, self.wiring = wiring.system, wiring
        self.columns = ["time"] + [f"{n}.{o}" for n in wiring.order for o in system.interfaces[n].columns]
        self.columns += [str(p) for p in wiring.sources]
        self.rows = Rows(len(self.columns))
        #: String outputs: ``component.variable`` -> [(time [s], value), ...] where it changed
        self.strings: dict[str, list[tuple[float, str]]] = {}
        #: the recorded outputs' places: (C array, [indices]) in column order (the compiled loop reads them too)
        self.segments: list[tuple[ctypes.Array, list[int]]] = []
        self._texts: list[tuple[ctypes.Array, int, list[tuple[float, str]]]] = []
        for name in wiring.order:
            b, interface = wiring.bound[name], system.interfaces[name]
            for output in interface.columns:
                channel, i = b.channel(output)
                if self.segments and self.segments[-1][0] is channel.out_values:
                    self.segments[-1][1].append(i)
                else:
                    self.segments.append((channel.out_values, [i]))
            for output in interface.strings:
                channel, i = b.channel(output)
                self._texts.append((channel.out_values, i, self.strings.setdefault(f"{name}.{output}", [])))

    def __call__(self, t: float) -> None:
        """Record the point ``t`` [s]."""
        values: list[Any] = [t]
        for array, indices in self.segments:
            values.extend([array[i] for i in indices])
        overrides = self.wiring.overrides
        values.extend(overrides[port] if port in overrides else fn(t) for port, fn in self.wiring.sources.items())
        self.rows.append(values)
        for array, i, changes in self._texts:
            text = str(from_c(array[i]))
            if not changes or changes[-1][1] != text:
                changes.append((t, text))
