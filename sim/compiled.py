"""Typed records with behaviour that compiled code calls: a NamedTuple whose methods numba
compiles where a kernel calls them.

A step backend (sim/stepio/) runs an action's loop in compiled code and calls into parts it
does not know: the robot's motor (sim/motor.py) and whatever controls the robot (the learner's
network).  Each part is a ``typing.NamedTuple`` of arrays and numbers, its named parameters,
with the methods the loop calls (``motor.command(output, state)``, ``controller.act(t)``).
numba types a NamedTuple by its class and its fields' types, so a loop is compiled once per
kind of part it is given: the method is resolved when the loop is compiled, inlined like any
other call, and the compiled loop is cached on disk like every other kernel (the class is
found again by its import path).  A part of a new kind is a new class with the same method
names; the loop's code does not change.

``compiled_methods(cls, *names)`` declares which methods of ``cls`` compiled code may call.
With numba off (NUMBA_DISABLE_JIT: the mutation run) the loop is plain Python and calls the
same methods as Python, so nothing is registered.
"""

from __future__ import annotations

import inspect

import numba
from numba.core import types
from numba.core.extending import overload_method

# per method name, the classes that have it compiled: one overload per name serves them all
# (numba lowers a method by its name and the type's class, here NamedTuple's)
_METHODS: dict[str, dict[type, object]] = {}


def _overload(name: str, function) -> None:
    def typer(*args):
        return _METHODS[name].get(getattr(args[0], "instance_class", None))

    typer.__signature__ = inspect.signature(function)
    typer.__name__ = typer.__qualname__ = f"compiled_{name}"
    overload_method(types.BaseNamedTuple, name, jit_options={"cache": True})(typer)


def compiled_methods(cls: type, *names: str) -> type:
    """Let compiled code call ``cls``'s methods ``names`` (on an instance it is given)."""
    if numba.config.DISABLE_JIT:
        return cls
    for name in names:
        function = getattr(cls, name)
        if name not in _METHODS:
            _METHODS[name] = {}
            _overload(name, function)
        elif inspect.signature(function) != inspect.signature(
                next(iter(_METHODS[name].values()))):
            raise TypeError(f"{cls.__name__}.{name} must take the arguments every other "
                            f"compiled {name} takes")
        _METHODS[name][cls] = function
    return cls
