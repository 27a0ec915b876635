"""Configs given as data, configs with some values changed, and the hash of a resolved config.

The Python API and the sweep make configs without a file of their own; they go through the
same models and messages as a file (:func:`fabgen.config.loader.validated`).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from fabgen import __version__
from fabgen.config.errors import ConfigError, ConfigIssue, KeyPath
from fabgen.config.loader import LoadedConfig, validated

__all__ = ["config_from_dict", "config_hash", "key_path", "with_values"]

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def key_path(dotted: str) -> KeyPath:
    """The key path of a dotted key: ``pattern.strips_left[1]`` -> ``("pattern",
    "strips_left", 1)``.

    Raises:
        ValueError: ``dotted`` is not names joined by dots, each with optional ``[i]``.
    """
    path: list[str | int] = []
    for part in dotted.split("."):
        match = _SEGMENT.fullmatch(part)
        if match is None:
            raise ValueError(
                f"{dotted!r} is not a dotted config key such as pattern.fold_angle or "
                "pattern.strips_left[1]"
            )
        path.append(match.group(1))
        path += [int(i) for i in re.findall(r"\[(\d+)\]", match.group(2))]
    return tuple(path)


def config_from_dict(
    data: Mapping[str, Any],
    *,
    source: str = "<config>",
    base_dir: str | Path | None = None,
    name: str | None = None,
    lines: Mapping[KeyPath, int] | None = None,
) -> LoadedConfig:
    """A config from plain data, validated as a file with that content would be.

    Args:
        data: the config as YAML would give it: mappings, lists, numbers, strings.
        source: how messages name it (a file name, where the data was read from one).
        base_dir: the folder a CSV curve's ``path`` is taken from; default the current one.
        name: the design's name where ``data`` has none (default ``config``).
        lines: line of each key path in ``source``, for messages (default none).

    Raises:
        ConfigError: every problem, each with its dotted key path.
    """
    if not isinstance(data, Mapping):
        issue = ConfigIssue(source, None, "", f"a config is a mapping, not {type(data).__name__}")
        raise ConfigError([issue])
    plain = _plain(dict(data))
    folder = Path.cwd() if base_dir is None else Path(base_dir)
    path = folder / f"{name or 'config'}.yaml"
    return validated(plain, path, source, dict(lines or {}), "")


def with_values(loaded: LoadedConfig, values: Mapping[str, Any]) -> LoadedConfig:
    """The config with each dotted key set to its value, validated again.

    Missing mappings on a key's way are made; a list item (``[i]``) must exist. The path,
    name and output folder stay those of ``loaded``.

    Raises:
        ConfigError: a key that cannot be set, or a value the models refuse (its dotted key).
    """
    data = copy.deepcopy(loaded.data)
    for dotted, value in values.items():
        try:
            _set(data, key_path(dotted), _plain(value))
        except (ValueError, KeyError, IndexError, TypeError) as err:
            raise ConfigError([ConfigIssue(str(loaded.path), None, dotted, str(err))]) from err
    changed = validated(data, loaded.path, str(loaded.path), loaded.lines, "")
    return _keep_place(changed, loaded)


def config_hash(loaded: LoadedConfig) -> str:
    """sha256 (hex) of a resolved config: its validated model as canonical JSON, the CSV
    points' bytes and fabgen's version; equal hashes mean equal designs."""
    model = loaded.config.model_dump(mode="json")
    head = json.dumps([__version__, loaded.name, model], sort_keys=True, separators=(",", ":"))
    digest = hashlib.sha256(head.encode("utf-8"))
    if loaded.points is not None:
        digest.update(loaded.points.astype("<f8").tobytes())
    return digest.hexdigest()


def _keep_place(changed: LoadedConfig, loaded: LoadedConfig) -> LoadedConfig:
    return dataclasses.replace(changed, name=loaded.name, output_dir=loaded.output_dir)


def _set(data: Any, path: KeyPath, value: Any) -> None:
    """Set ``data[path] = value``, making the mappings on the way."""
    node = data
    for i, seg in enumerate(path[:-1]):
        nxt = path[i + 1]
        if isinstance(seg, int):
            if not isinstance(node, list) or seg >= len(node):
                raise IndexError(f"no item [{seg}] here: the list has {_len(node)} items")
            node = node[seg]
            continue
        if not isinstance(node, dict):
            raise TypeError(f"{seg!r} is set inside a value that is not a mapping")
        if seg not in node or node[seg] is None:
            if isinstance(nxt, int):
                raise IndexError(f"{seg!r} is not a list in the config, so has no item [{nxt}]")
            node[seg] = {}
        node = node[seg]
    last = path[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise IndexError(f"no item [{last}] here: the list has {_len(node)} items")
    elif not isinstance(node, dict):
        raise TypeError(f"{last!r} is set inside a value that is not a mapping")
    node[last] = value


def _len(node: Any) -> int:
    return len(node) if isinstance(node, list) else 0


def _plain(value: Any) -> Any:
    """``value`` as YAML-like plain data: numpy scalars and arrays, tuples and paths too."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return _plain(value.tolist())
    if isinstance(value, Path):
        return str(value)
    return value
