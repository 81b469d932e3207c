"""Prebuilt serialized messages, one per robot, whose numeric fields are rewritten in place.

Publishing a Python message makes rclpy convert it field by field to C and serialize it
(an Odometry, with its two 36-double covariances, costs about twice a publish of the
same bytes). The simulator's per-robot messages differ from step to step only in a few
numbers at fixed places: :class:`SerializedMessages` serializes each robot's message
once, finds those places (by writing sentinel values and looking for their bytes) and
then writes the numbers of all robots at once with numpy, so each publish hands ready
CDR bytes to ``Publisher.publish``. They decode to exactly the message ``serialize_message``
would have sent (only CDR padding bytes, which carry nothing, may differ).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rclpy.serialization import serialize_message

Setter = Callable[[Any, Any], None]


def attribute_setter(path: str) -> Setter:
    """A function setting the dotted attribute ``path`` (e.g. ``"twist.linear.x"``) of a message to a value."""
    *parents, leaf = path.split(".")

    def set_field(msg, value) -> None:
        for name in parents:
            msg = getattr(msg, name)
        setattr(msg, leaf, value)
    return set_field


@dataclass(frozen=True)
class Field:
    """A numeric field: how to set it on a message, its CDR dtype and element count."""

    set: Setter
    dtype: str
    count: int = 1


def _sentinels(dtype: np.dtype, count: int, k: int) -> np.ndarray:
    """``count`` values of ``dtype`` whose bytes are unlikely to occur anywhere else (field ``k``)."""
    if dtype.kind == "f":
        return (np.arange(count) + 1.0) * -7.123456789e-3 - 1234.5678 * (k + 1)
    base = 0x5A3C0000 + 0x100 * k if dtype.itemsize == 4 else 0x5A3C
    return np.arange(count) + base


class SerializedMessages:
    """One serialized message per robot, with ``fields`` rewritten for all robots at once.

    Args:
        messages: each robot's template message (the fixed parts: frame ids, limits...).
        fields: name -> :class:`Field`; arrays (``count`` > 1) must keep their length.
    """

    def __init__(self, messages: Sequence[Any], fields: Mapping[str, Field]):
        self.fields = dict(fields)
        self.n = len(messages)
        layouts: dict[tuple, list[int]] = {}
        images: list[bytes] = []
        for i, msg in enumerate(messages):
            for k, f in enumerate(self.fields.values()):
                values = _sentinels(np.dtype(f.dtype), f.count, k)
                f.set(msg, values.astype(f.dtype) if f.count > 1 else values.astype(f.dtype)[0].item())
            data = serialize_message(msg)
            offsets = []
            for k, (name, f) in enumerate(self.fields.items()):
                pattern = _sentinels(np.dtype(f.dtype), f.count, k).astype(f.dtype).tobytes()
                at = data.find(pattern)
                if at < 0 or data.find(pattern, at + 1) >= 0:
                    raise ValueError(f"field {name!r} not found exactly once in the serialized {type(msg).__name__}")
                offsets.append(at)
            images.append(data)
            layouts.setdefault((len(data), tuple(offsets)), []).append(i)
        self._groups = []
        self._rows: list[np.ndarray] = [None] * self.n  # type: ignore[list-item]
        for (size, offsets), robots in layouts.items():
            buf = np.stack([np.frombuffer(images[i], dtype=np.uint8) for i in robots])
            views = {}
            for (name, f), at in zip(self.fields.items(), offsets):
                dtype = np.dtype(f.dtype)
                shape, strides = ((len(robots),), (size,)) if f.count == 1 else \
                    ((len(robots), f.count), (size, dtype.itemsize))
                views[name] = np.ndarray(shape, dtype=dtype, buffer=buf, offset=at, strides=strides)
            index = np.array(robots)
            self._groups.append((index, views))
            for row, i in enumerate(robots):
                self._rows[i] = buf[row]

    def set(self, name: str, values) -> None:
        """Write field ``name`` of every robot: a scalar (all alike), (N,) or (N, count) values."""
        values = np.asarray(values)
        for index, views in self._groups:
            views[name][...] = values if values.ndim == 0 else values[index]

    def data(self, i: int) -> bytes:
        """Robot ``i``'s serialized message as it stands."""
        return self._rows[i].tobytes()
