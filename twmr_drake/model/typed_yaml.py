"""Typed YAML configs: one loader for scenarios, hardware profiles, sweep configs and overlays.

A config is a dataclass read with pydrake's ``yaml_load_typed``, then checked by the config's own
validation.  Before pydrake sees the text, :func:`check_schema` walks the YAML node tree beside the
dataclass's type hints, so that a document pydrake would read wrongly, or reject without naming the
field, fails with the field's dotted path:

- a key given twice in one mapping (YAML's last-wins would silently drop the first value);
- an unknown key, a mapping or a list where a number goes, a string where a number goes, a float
  where an integer goes (``seed: 1.7``), a list where a mapping goes, an unknown ``!Tag``;
- a file that is not UTF-8 text, or not one YAML document.

:func:`load_typed` turns every failure into the caller's error type with a message naming the
source::

    <what> file not found: <path>
    cannot load <what> <source>: <field>: <what is wrong>
    <what> <source>: <the validation's message>

(``source`` is the file path, or ``<text>`` for YAML text).  Writing is pydrake's
``yaml_dump_typed``.
"""

import copy
import dataclasses
import types
import typing
from collections.abc import Callable
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

__all__ = ["load_typed", "check_schema", "MAX_FILE_BYTES"]

#: The largest YAML file read [bytes]: every config of the package is a few kB; a larger file is
#: not one of them (and reading it would only cost memory).
MAX_FILE_BYTES = 4 * 1024 * 1024

# What yaml_load_typed raises for text that does not fit the schema.
_LOAD_ERRORS = (RuntimeError, KeyError, TypeError, ValueError, AttributeError, AssertionError)

_NULL = "tag:yaml.org,2002:null"
_STR = "tag:yaml.org,2002:str"
_BOOL_WORDS = {"true", "false", "True", "False", "TRUE", "FALSE"}
_SPECIAL_FLOATS = {".nan", ".NaN", ".NAN", ".inf", ".Inf", ".INF", "+.inf", "-.inf", "+.Inf"}
_SPECIAL_FLOATS |= {"-.Inf", "+.INF", "-.INF"}


class _SchemaError(ValueError):
    """A node that does not fit the schema (the message starts with the field's path)."""


def _describe(node) -> str:
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    return repr(node.value)[:60]


def _fail(path: str, message: str):
    raise _SchemaError(f"{path or 'the document'}: {message}")


def _is_null(node) -> bool:
    return isinstance(node, yaml.ScalarNode) and node.tag == _NULL


def _check_float(node, path: str) -> None:
    if not isinstance(node, yaml.ScalarNode):
        _fail(path, f"must be a number, got {_describe(node)}")
    text = node.value.strip()
    if node.style is None and text in _SPECIAL_FLOATS:
        return
    if node.style is not None or text in _BOOL_WORDS:
        _fail(path, f"must be a number, got {_describe(node)}")
    try:
        float(text)
    except ValueError:
        _fail(path, f"must be a number, got {_describe(node)}")


def _check_int(node, path: str) -> None:
    if not isinstance(node, yaml.ScalarNode) or node.style is not None:
        _fail(path, f"must be an integer, got {_describe(node)}")
    try:
        int(node.value.strip())
    except ValueError:
        _fail(path, f"must be an integer, got {_describe(node)}")


def _check_bool(node, path: str) -> None:
    if not (isinstance(node, yaml.ScalarNode) and node.value.strip() in _BOOL_WORDS):
        _fail(path, f"must be true or false, got {_describe(node)}")


def _check_str(node, path: str) -> None:
    if not isinstance(node, yaml.ScalarNode) or node.tag != _STR:
        _fail(path, f"must be a string, got {_describe(node)}")


def _check_dataclass(schema, node, path: str) -> None:
    if not isinstance(node, yaml.MappingNode):
        _fail(path, f"must be a mapping of {schema.__name__}'s fields, got {_describe(node)}")
    hints = typing.get_type_hints(schema)
    known = [f.name for f in dataclasses.fields(schema)]
    seen = set()
    for key, value in node.value:
        name = key.value if isinstance(key, yaml.ScalarNode) else None
        where = f"{path}.{name}" if path else str(name)
        if name is None:
            _fail(path, f"keys must be names, got {_describe(key)}")
        if name in seen:
            _fail(where, f"the key '{name}' is given twice (line {key.start_mark.line + 1})")
        seen.add(name)
        if name not in known:
            _fail(where, f"unknown key; known: {', '.join(known)}")
        check_schema(hints[name], value, where)


def check_schema(schema, node, path: str = "") -> None:
    """Check the YAML node ``node`` (from ``yaml.compose``) against the type ``schema`` (a
    dataclass, or a field's type hint); raise ValueError starting with the field's dotted path."""
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(schema) if a is not type(None)]
        if _is_null(node):
            if len(options) < len(typing.get_args(schema)):
                return
            _fail(path, "must not be null")
        tagged = [a for a in options if dataclasses.is_dataclass(a)]
        if len(tagged) > 1 and node.tag.startswith("!"):
            chosen = [a for a in tagged if a.__name__ == node.tag[1:]]
            if not chosen:
                allowed = ", ".join(f"!{a.__name__}" for a in tagged)
                _fail(path, f"unknown tag {node.tag}; allowed: {allowed}")
            return check_schema(chosen[0], node, path)
        if len(options) == 1:
            return check_schema(options[0], node, path)
        return  # a union of plain types: pydrake decides
    if dataclasses.is_dataclass(schema):
        return _check_dataclass(schema, node, path)
    if origin in (list, tuple):
        if not isinstance(node, yaml.SequenceNode):
            _fail(path, f"must be a list, got {_describe(node)}")
        args = typing.get_args(schema)
        if args and args[-1] is not Ellipsis:
            for i, item in enumerate(node.value):
                check_schema(
                    args[0] if origin is list else args[min(i, len(args) - 1)], item, f"{path}[{i}]"
                )
        return
    if origin is dict:
        if not isinstance(node, yaml.MappingNode):
            _fail(path, f"must be a mapping, got {_describe(node)}")
        keys = set()
        value_type = typing.get_args(schema)[1] if typing.get_args(schema) else None
        for key, value in node.value:
            if key.value in keys:
                _fail(f"{path}.{key.value}", "the key is given twice")
            keys.add(key.value)
            if value_type is not None:
                check_schema(value_type, value, f"{path}.{key.value}")
        return
    if _is_null(node) and schema in (float, int, bool, str):
        _fail(path, "must not be null")
    if schema is float:
        _check_float(node, path)
    elif schema is bool:
        _check_bool(node, path)
    elif schema is int:
        _check_int(node, path)
    elif schema is str:
        _check_str(node, path)


def _compose(text: str):
    """The YAML node tree of one document (None for an empty one)."""
    nodes = list(yaml.compose_all(text))
    if len(nodes) > 1:
        raise _SchemaError(f"holds {len(nodes)} YAML documents; give one")
    return nodes[0] if nodes else None


#: (schema, child_name, check_text, text) whose checks passed, in this process: a worker process
#: loads the same profile and scenario texts for every run, and the check (a pure-Python walk of
#: the YAML nodes) costs more than pydrake's typed load itself.  Bounded: cleared when full.
_CHECKED: set = set()
_MAX_CHECKED = 256
#: The typed configs of those texts (loaded without ``defaults``): pydrake's typed load walks the
#: YAML in pure Python too.  Handed out as copies.
_LOADED: dict = {}


class _Checked(Exception):
    """Control flow: the text's structural check is already known to pass."""


def load_typed(
    schema: type,
    *,
    what: str,
    error: type[ValueError] = ValueError,
    path=None,
    text: str | None = None,
    child_name: str | None = None,
    defaults=None,
    check_text: Callable[[str, str], None] | None = None,
    hint: Callable[[str], str] | None = None,
    validate: Callable[[object, str], object] | None = None,
):
    """One YAML document (``path`` or ``text``) as an instance of the dataclass ``schema``.

    ``schema`` is the dataclass, ``what`` what it is for the messages ("hardware profile", "sweep
    config", ...), ``error`` the exception raised (a ValueError subclass; one raised by
    ``check_text`` or ``validate`` passes through, any other ValueError of ``validate`` is wrapped
    in one).  Give exactly one of ``path`` (the file, UTF-8, at most :data:`MAX_FILE_BYTES`) and
    ``text`` (the YAML).  ``child_name``: load the mapping under this top-level key instead of the
    whole document; ``defaults``: an instance whose values the YAML is merged over;
    ``check_text(text, source)``: run on the text before parsing (e.g. a check pydrake does not
    make); ``hint(message) -> str``: appended to a parse error's message; ``validate(config,
    source) -> config``: the config's validation, whose result is returned.
    """
    if (path is None) == (text is None):
        raise TypeError("load_typed: give exactly one of path and text")
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise error(f"{what} file not found: {path}")
        source = str(path)
        try:
            size = path.stat().st_size
            if size > MAX_FILE_BYTES:
                raise error(
                    f"cannot load {what} {source}: {size} bytes, more than the "
                    f"{MAX_FILE_BYTES} a config may have"
                )
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as err:
            raise error(
                f"cannot load {what} {source}: not UTF-8 text (byte {err.start}): is it YAML?"
            ) from None
        except OSError as err:
            raise error(f"cannot read {what} {source}: {err.strerror or err}") from None
    else:
        source = "<text>"
    if "\x00" in text:
        raise error(f"cannot load {what} {source}: the text holds NUL bytes: is it YAML?")
    key = (schema, child_name, check_text, text)
    if check_text is not None and key not in _CHECKED:
        check_text(text, source)
    try:
        if key in _CHECKED:  # this very text passed these checks before
            raise _Checked
        node = _compose(text)
        if node is not None and child_name is not None:
            if not isinstance(node, yaml.MappingNode):
                raise _SchemaError(f"must be a mapping with the key '{child_name}'")
            found = [v for k, v in node.value if k.value == child_name]
            if len(found) != 1:
                raise _SchemaError(
                    f"'{child_name}' must be a key of the document once, found {len(found)}"
                )
            node = found[0]
        if node is None or _is_null(node):
            raise _SchemaError("the document is empty")
        check_schema(schema, node, "")
        if len(_CHECKED) >= _MAX_CHECKED:
            _CHECKED.clear()
        _CHECKED.add(key)
    except _Checked:
        pass
    except _SchemaError as err:
        raise error(f"cannot load {what} {source}: {err}") from None
    except yaml.YAMLError as err:
        message = " ".join(str(err).split())
        raise error(f"cannot load {what} {source}: not valid YAML: {message}") from None
    kwargs = {} if child_name is None else {"child_name": child_name}
    if defaults is None and key in _LOADED:  # a copy: the caller may change what it gets
        config = copy.deepcopy(_LOADED[key])
    else:
        try:
            config = yaml_load_typed(schema=schema, data=text, defaults=defaults, **kwargs)
        except _LOAD_ERRORS as err:
            extra = hint(str(err)) if hint is not None else ""
            raise error(f"cannot load {what} {source}: {err}{extra}") from None
        if defaults is None:
            if len(_LOADED) >= _MAX_CHECKED:
                _LOADED.clear()
            _LOADED[key] = copy.deepcopy(config)
    if validate is None:
        return config
    try:
        return validate(config, source)
    except error:
        raise
    except ValueError as err:
        raise error(f"{what} {source}: {err}") from None
