"""Read plain data out of a pickle without unpickling it.

PyTables stores some HDF5 attributes (pandas' ``"table"`` layout keeps its
column labels there) as pickles. :func:`pickle.loads` would run whatever
callable a file names; :func:`plain_data` instead walks the opcodes with
:func:`pickletools.genops` (a disassembler: it executes nothing) and builds
the value on its own stack, accepting only opcodes that make ``None``, bools,
ints, floats, str, bytes, lists, tuples and dicts. Any opcode that refers to a
class or a callable (``GLOBAL``, ``STACK_GLOBAL``, ``REDUCE``, ``BUILD``,
``INST``, ``OBJ``, ``NEWOBJ``, ``EXT*``, persistent ids ...) is refused with
:class:`PickledObjectError`.
"""

from __future__ import annotations

import pickletools

__all__ = ["PickledObjectError", "plain_data"]

_MAX_ITEMS = 10_000_000


class PickledObjectError(ValueError):
    """A pickle holds something other than plain data (a class, a callable), or is malformed."""


class _Mark:
    pass


_MARK = _Mark()

_LEAF = {
    "INT", "BININT", "BININT1", "BININT2", "LONG", "LONG1", "LONG4", "FLOAT", "BINFLOAT",
    "UNICODE", "SHORT_BINUNICODE", "BINUNICODE", "BINUNICODE8", "STRING", "BINSTRING",
    "SHORT_BINSTRING", "BINBYTES", "SHORT_BINBYTES", "BINBYTES8",
}
_CONST = {"NONE": None, "NEWTRUE": True, "NEWFALSE": False}


def _pop_mark(stack: list) -> list:
    for k in range(len(stack) - 1, -1, -1):
        if stack[k] is _MARK:
            items = stack[k + 1 :]
            del stack[k:]
            return items
    raise PickledObjectError("malformed pickle: no MARK")


def plain_data(data: bytes):
    """The value of a data-only pickle (protocols 0-5), or :class:`PickledObjectError`.

    Parameters
    ----------
    data : bytes
        The pickle.

    Returns
    -------
    object
        ``None``, bool, int, float, str, bytes, list, tuple or dict (nested).
    """
    if not isinstance(data, (bytes, bytearray)):
        raise PickledObjectError(f"expected pickle bytes, got {type(data).__name__}")
    stack: list = []
    memo: dict = {}
    try:
        ops = pickletools.genops(bytes(data))
        for op, arg, _pos in ops:
            name = op.name
            if name in ("PROTO", "FRAME"):
                continue
            if name == "STOP":
                if len(stack) != 1 or stack[0] is _MARK:
                    raise PickledObjectError("malformed pickle: bad stack at STOP")
                return stack[0]
            if name in _LEAF:
                if name.startswith("STRING") or name.endswith("BINSTRING"):
                    arg = arg if isinstance(arg, str) else bytes(arg).decode("latin-1")
                stack.append(arg)
            elif name in _CONST:
                stack.append(_CONST[name])
            elif name == "MARK":
                stack.append(_MARK)
            elif name == "EMPTY_LIST":
                stack.append([])
            elif name == "EMPTY_DICT":
                stack.append({})
            elif name == "EMPTY_TUPLE":
                stack.append(())
            elif name == "LIST":
                stack.append(_pop_mark(stack))
            elif name == "TUPLE":
                stack.append(tuple(_pop_mark(stack)))
            elif name in ("TUPLE1", "TUPLE2", "TUPLE3"):
                k = int(name[-1])
                if len(stack) < k:
                    raise PickledObjectError("malformed pickle: short stack")
                items = tuple(stack[-k:])
                del stack[-k:]
                stack.append(items)
            elif name == "DICT":
                items = _pop_mark(stack)
                stack.append(_pairs({}, items))
            elif name == "APPEND":
                v = stack.pop()
                _target(stack, list).append(v)
            elif name == "APPENDS":
                items = _pop_mark(stack)
                _target(stack, list).extend(items)
            elif name == "SETITEM":
                v = stack.pop()
                k = stack.pop()
                _pairs(_target(stack, dict), [k, v])
            elif name == "SETITEMS":
                items = _pop_mark(stack)
                _pairs(_target(stack, dict), items)
            elif name in ("PUT", "BINPUT", "LONG_BINPUT"):
                memo[arg] = stack[-1]
            elif name == "MEMOIZE":
                memo[len(memo)] = stack[-1]
            elif name in ("GET", "BINGET", "LONG_BINGET"):
                if arg not in memo:
                    raise PickledObjectError("malformed pickle: unknown memo key")
                stack.append(memo[arg])
            elif name == "POP":
                stack.pop()
            elif name == "POP_MARK":
                _pop_mark(stack)
            elif name == "DUP":
                stack.append(stack[-1])
            else:
                raise PickledObjectError(
                    f"the pickle uses opcode {name} (it builds a Python object, not plain data); "
                    "fauna_nb never unpickles files"
                )
            if len(stack) > _MAX_ITEMS:
                raise PickledObjectError("pickle too large")
    except PickledObjectError:
        raise
    except (ValueError, IndexError, KeyError, TypeError, EOFError, UnicodeDecodeError) as exc:
        raise PickledObjectError(f"malformed pickle ({exc})") from None
    raise PickledObjectError("malformed pickle: no STOP")


def _target(stack: list, kind: type):
    if not stack or not isinstance(stack[-1], kind):
        raise PickledObjectError(f"malformed pickle: expected a {kind.__name__} on the stack")
    return stack[-1]


def _pairs(d: dict, items: list) -> dict:
    if len(items) % 2:
        raise PickledObjectError("malformed pickle: odd number of dict items")
    for k in range(0, len(items), 2):
        key = items[k]
        if isinstance(key, (list, dict, _Mark)):
            raise PickledObjectError("malformed pickle: unhashable dict key")
        d[key] = items[k + 1]
    return d
