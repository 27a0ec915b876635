"""YAML read into plain data with the line of every key path.

The text is parsed into a node tree (libyaml where PyYAML has it) and built into mappings,
lists and scalars by :class:`YamlTree`, which records each key path's line and collects the
problems a designer should hear about (duplicate keys, bad merges, unreadable values) as
issues. Files that would take the parser seconds or expand without bound (deep flow nesting,
alias bombs) are refused before or while building.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import yaml
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from fabgen.config.errors import ConfigError, ConfigIssue, KeyPath, _dotted, _fail

__all__ = ["YamlTree", "compose", "line_of"]

# Aliases can make a small file expand exponentially ("billion laughs"); a real config is tiny.
# A file of MAX_CONFIG_BYTES holds fewer than MAX_CONFIG_BYTES / 2 values without aliases.
_MAX_NODES = 200_000
_MAP_TAG = "tag:yaml.org,2002:map"
_SEQ_TAG = "tag:yaml.org,2002:seq"
_MERGE_TAG = "tag:yaml.org,2002:merge"
_FLOAT_TAG = "tag:yaml.org,2002:float"
_INT_TAG = "tag:yaml.org,2002:int"
_STR_TAG = "tag:yaml.org,2002:str"


# libyaml's parser when PyYAML was built with it: several times faster than the pure-Python one.
_BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Loader(_BaseLoader):  # type: ignore[misc, valid-type]
    """SafeLoader that also reads ``1e3`` and ``2.5e-3`` as numbers.

    YAML 1.1 (PyYAML) needs a dot and a signed exponent (``1.0e+3``); anything else is text,
    which would then be rejected as "expected a number, found '1e3'", a needless surprise.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def line_of(node: Node) -> int:
    """1-based line where ``node`` starts."""
    return node.start_mark.line + 1


class YamlTree:
    """Plain data built from a YAML node tree, with the line of every key path.

    Attributes:
        file: the file as named in issues.
        lines: 1-based line of each key path built so far.
        issues: the problems found building, in the order met.
    """

    def __init__(self, file: str) -> None:
        self.file = file
        self.lines: dict[KeyPath, int] = {}
        self.issues: list[ConfigIssue] = []
        self._constructor = SafeConstructor()
        self._open: set[int] = set()  # ids of collections being built: detects alias loops
        self._count = 0

    def _issue(self, line: int | None, path: KeyPath, message: str) -> None:
        self.issues.append(ConfigIssue(self.file, line, _dotted(path), message))

    def build(self, node: Node, path: KeyPath = ()) -> Any:
        """Plain Python data for ``node``; records lines and structural issues on the way."""
        self._count += 1
        if self._count > _MAX_NODES:
            raise ConfigError(
                [
                    ConfigIssue(
                        self.file,
                        None,
                        "",
                        f"more than {_MAX_NODES} values once aliases are "
                        "expanded; this is not a config file",
                    )
                ]
            )
        if isinstance(node, ScalarNode):
            return self._scalar(node, path)
        if id(node) in self._open:
            self._issue(line_of(node), path, "an alias refers to a value that contains it")
            return None
        if node.tag not in (_MAP_TAG, _SEQ_TAG):
            self._issue(line_of(node), path, f"unsupported YAML tag {node.tag!r}")
            return None
        self._open.add(id(node))
        try:
            if isinstance(node, SequenceNode):
                items = []
                for i, item in enumerate(node.value):
                    self.lines[path + (i,)] = line_of(item)
                    items.append(self.build(item, path + (i,)))
                return items
            assert isinstance(node, MappingNode)
            mapping = {}
            for name, (line, value) in self._entries(node, path).items():
                self.lines[path + (name,)] = line
                mapping[name] = self.build(value, path + (name,))
            return mapping
        finally:
            self._open.discard(id(node))

    def _scalar(self, node: ScalarNode, path: KeyPath) -> Any:
        """The value of a scalar; an unreadable one is an issue on its line."""
        text = node.value
        if node.tag == _STR_TAG:
            return text  # what SafeConstructor.construct_yaml_str returns
        # Plain numbers, the bulk of a long point list, without the YAML constructor: Python
        # reads a YAML 1.1 float the same way (else ValueError: ".inf", "1:30"), and an int
        # of digits without a leading 0 (YAML 1.1 reads "012" as octal).
        if node.tag == _FLOAT_TAG:
            try:
                return float(text)
            except ValueError:
                pass
        elif node.tag == _INT_TAG and text.isdigit() and (text[0] != "0" or text == "0"):
            try:
                return int(text)
            except ValueError:
                pass  # too many digits: worded below
        constructors = self._constructor.yaml_constructors
        # Called directly, not through construct_object, which would memoise every node.
        construct = constructors.get(node.tag) or constructors[None]
        try:
            return construct(self._constructor, node)
        except yaml.YAMLError as exc:
            problem = getattr(exc, "problem", None) or str(exc)
            self._issue(line_of(node), path, f"cannot read this value: {problem}")
        except ValueError as exc:
            # int() refuses more than sys.get_int_max_str_digits() digits (4300 by default).
            if node.tag.endswith(":int"):
                message = f"a whole number of {len(node.value)} characters is far out of range"
            else:
                message = f"cannot read this value: {exc}"
            self._issue(line_of(node), path, message)
        return None

    def _entries(self, node: MappingNode, path: KeyPath) -> dict[str, tuple[int, Node]]:
        """Line of the key and value node of each key of a mapping, ``<<`` merges expanded."""
        own: dict[str, tuple[int, Node]] = {}
        first_line: dict[str, int] = {}
        merges: list[Node] = []
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                merges.append(value_node)
                continue
            if not isinstance(key_node, ScalarNode):
                self._issue(
                    line_of(key_node), path, "a key must be a plain word, not a list or mapping"
                )
                continue
            # The key's text, not its YAML 1.1 value: `on:` is the word "on", not True.
            name = str(key_node.value)
            line = line_of(key_node)
            if name in first_line:
                self._issue(
                    line,
                    path + (name,),
                    f"duplicate key '{name}' (first on line {first_line[name]}); "
                    "YAML would silently keep only the last one",
                )
            else:
                first_line[name] = line
            own[name] = (line, value_node)
        merged: dict[str, tuple[int, Node]] = {}
        for value_node in merges:
            if isinstance(value_node, MappingNode):
                sources = [value_node]
            elif isinstance(value_node, SequenceNode) and all(
                isinstance(s, MappingNode) for s in value_node.value
            ):
                sources = list(value_node.value)
            else:
                self._issue(
                    line_of(value_node),
                    path,
                    "'<<' must be followed by a mapping (an alias such as *base) or a list of them",
                )
                continue
            for source in sources:
                if id(source) in self._open:
                    self._issue(line_of(source), path, "'<<' merges a mapping into itself")
                    continue
                self._open.add(id(source))
                try:
                    entries = self._entries(source, path)
                finally:
                    self._open.discard(id(source))
                # Earlier merge sources win over later ones, and explicit keys over all (YAML).
                for name, entry in entries.items():
                    if name not in own and name not in merged:
                        merged[name] = entry
        return {**merged, **own}


#: Deeper flow nesting (``[[[...``) is certainly not a config; YAML parsers keep a list per
#: level that they scan at every token, so 20,000 levels take seconds.
_MAX_FLOW_DEPTH = 200


def _flow_depth(text: str) -> int:
    """Upper bound of the nesting of ``[`` and ``{`` (brackets in quotes count too)."""
    codes = np.frombuffer(text.encode("utf-32-le"), dtype=np.uint32)
    step = np.isin(codes, (ord("["), ord("{"))).astype(np.int64)
    step -= np.isin(codes, (ord("]"), ord("}")))
    return int(np.cumsum(step).max(initial=0))


def compose(text: str, file: str) -> Node | None:
    """The node tree of a YAML text; None for an empty one.

    Raises:
        ConfigError: the text is not YAML, or is nested too deeply to parse in good time.
    """
    if _flow_depth(text) > _MAX_FLOW_DEPTH:
        # Refused before parsing: both YAML parsers take time quadratic in the depth.
        raise _fail(file, f"values are nested too deeply (more than {_MAX_FLOW_DEPTH} levels)")
    try:
        return yaml.compose(text, Loader=_Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        # PyYAML words its errors to be read as "<context>, <problem>".
        detail = exc.problem or ""
        if exc.context:
            where = exc.context_mark.line + 1 if exc.context_mark else None
            context = exc.context if where in (None, line) else f"{exc.context} (line {where})"
            detail = f"{context}, {detail}" if detail else context
        raise _fail(file, f"invalid YAML: {detail or exc}", line) from exc
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        raise _fail(
            file, f"invalid YAML: character {exc.character!r} is not allowed", line
        ) from exc
    except yaml.YAMLError as exc:
        raise _fail(file, f"invalid YAML: {exc}") from exc
