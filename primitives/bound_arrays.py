"""Array attributes that keep their array, so a table of many objects' arrays can view them.

A primitive evaluates its standard tasks in one compiled call (``task_table``), which reads every
task's goal, feedforward and gains from one buffer. For that the tasks' attributes must be views
of that buffer, and stay so: an assignment of an array of the same shape writes into the array
the attribute holds (``InPlaceArray``) instead of binding a new one. ``bind`` makes an attribute a
view of a table's array (its present value copied in).
"""

from __future__ import annotations

from typing import Any

import numpy as np


class InPlaceArray:
    """A float array attribute: assigning a value of its shape writes into the array it holds
    (a copy of the value); another shape binds a copy of the value, unless the attribute is bound
    to a table (``bind``), whose shape it then must keep."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name
        self.slot = f"_{name}"

    def __get__(self, instance: Any, owner: type | None = None) -> Any:
        if instance is None:
            return self
        return instance.__dict__[self.slot]

    def __set__(self, instance: Any, value: Any) -> None:
        value = np.asarray(value, dtype=float)
        held = instance.__dict__.get(self.slot)
        if held is not None and held.shape == value.shape:
            held[...] = value
        elif held is not None and instance.__dict__.get("_bound_to") is not None:
            raise ValueError(f"{type(instance).__name__}.{self.name}: shape {value.shape} differs from the bound "
                             f"shape {held.shape}")
        else:
            instance.__dict__[self.slot] = value.copy()


def bind(instance: Any, name: str, view: np.ndarray, owner: object) -> None:
    """Make ``instance``'s ``InPlaceArray`` attribute ``name`` the array ``view`` (the present value
    copied into it), owned by ``owner`` (``bound_to``)."""
    attribute = type(instance).__dict__.get(name) or next(
        vars(klass)[name] for klass in type(instance).__mro__ if name in vars(klass))
    if not isinstance(attribute, InPlaceArray):
        raise TypeError(f"{type(instance).__name__}.{name} is not an InPlaceArray")
    view[...] = np.asarray(getattr(instance, name), dtype=float).reshape(view.shape)
    instance.__dict__[attribute.slot] = view
    instance.__dict__["_bound_to"] = owner


def bound_to(instance: Any) -> object | None:
    """The table ``instance``'s attributes are bound to (``bind``), or None."""
    return instance.__dict__.get("_bound_to")
