"""Read a model file and load YAML safely, within budgets.

* The file: only a regular file is read (a directory, device or FIFO is refused without
  blocking on it), at most ``limit("file_bytes")`` bytes, strictly UTF-8.
* The YAML: a SafeLoader (no tag constructs an object or runs code) whose composer
  counts as it builds: nesting depth (``yaml_depth``: refused before Python's recursion
  limit is near) and nodes with every alias expanded (``yaml_nodes``: a file of a million
  scalars or a "billion laughs" is refused after the budget's nodes, never expanded or
  composed whole); an alias to a value still being composed is a recursive alias. The
  composed graph is then checked *before* anything is constructed, walked without
  recursion: no complex (non-scalar) key, no duplicate key, no integer too long to
  convert, and every scalar constructible whatever its tag (``!!bool maybe`` is one
  line naming the key). Merge keys (``<<: *base``) are YAML 1.1's: the explicit keys
  of the mapping win over the merged ones. Each problem names the full key path.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import yaml

from ftcgen.errors import InputError, check_limit, clean, limit, over_limit, shown

MAX_INT_CHARS = 100  # longer integer literals are never a valid value, and int() of them is slow


def read_source(path: str | Path) -> str:
    """The text of a model file; InputError (no path, the caller adds the file name) otherwise."""
    max_bytes = limit("file_bytes")
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer; it is refused below.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise InputError("", f"cannot read file: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InputError("", f"cannot read file: {_file_kind(info.st_mode)}, not a regular file")
        if info.st_size > max_bytes:
            raise over_limit("file_bytes", "", info.st_size)
        chunks, size = [], 0
        while size <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise InputError("", f"cannot read file: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if size > max_bytes:
        raise over_limit("file_bytes", "")
    data = b"".join(chunks)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError("", f"not UTF-8 text: byte 0x{data[exc.start]:02x} at line {line} "
                             f"(offset {exc.start})") from None


def _file_kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "a special file"


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader whose composer enforces the depth and node budgets as it builds each node.

    Every node composed counts one, every alias the size of its anchor's value with
    aliases expanded: the count stops the composer at the budget, so a file of a million
    scalars or a "billion laughs" costs the budget's time and memory, never the file's.
    An alias to a node still being composed is a value containing itself: refused here.
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._max_depth = limit("yaml_depth")
        self._count = 0
        self._max_nodes = limit("yaml_nodes")
        self._sizes: dict[int, int] = {}  # expanded size of each finished anchored node

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        mark = event.start_mark
        at = f" at line {mark.line + 1}, column {mark.column + 1}"
        if isinstance(event, yaml.AliasEvent):
            target = self.anchors.get(event.anchor)
            if target is not None:  # an undefined alias: the composer's own error below
                if id(target) not in self._sizes:
                    raise InputError("", f"recursive alias *{clean(str(event.anchor))} (a value that contains itself){at}")
                self._add(self._sizes[id(target)], at)
            return super().compose_node(parent, index)  # type: ignore[no-untyped-call]
        self._depth += 1
        try:
            if self._depth > self._max_depth:
                raise over_limit("yaml_depth", "", self._depth, at)
            before = self._count
            self._add(1, at)
            node = super().compose_node(parent, index)  # type: ignore[no-untyped-call]
            if getattr(event, "anchor", None) is not None:
                self._sizes[id(node)] = self._count - before
            return node
        finally:
            self._depth -= 1

    def _add(self, nodes: int, at: str) -> None:
        self._count += nodes
        if self._count > self._max_nodes:
            raise over_limit("yaml_nodes", "", None, at)


def load_yaml(text: str, where: str = "") -> Any:
    """Parse YAML ``text`` (a file's, or a ``--set`` value) into plain data; errors carry ``where``."""
    loader = None
    try:
        loader = _BoundedLoader(text)  # the reader already refuses control characters here
        node = loader.get_single_node()  # type: ignore[no-untyped-call]
        if node is None:
            return None
        _check_graph(loader, node)
        return loader.construct_document(node)  # type: ignore[no-untyped-call]
    except InputError as exc:
        raise InputError(_join(where, exc.path), exc.problem) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        context = ""
        if exc.context and exc.problem:
            cm = exc.context_mark
            context = f" ({exc.context}{f' at line {cm.line + 1}' if cm is not None else ''})"
        raise InputError(where, f"YAML syntax error at {at}: {exc.problem or exc.context}{context}") from None
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1 if isinstance(exc.position, int) else "?"
        what = f"character #x{exc.character:04x}" if isinstance(exc.character, int) else "character"
        raise InputError(where, f"YAML error at line {line}: unacceptable {what} (control characters are not allowed)") from None
    except yaml.YAMLError as exc:
        raise InputError(where, f"YAML error: {exc}") from None
    finally:
        if loader is not None:
            loader.dispose()  # type: ignore[no-untyped-call]


# ------------------------------------------------------------------ the node graph, before construction

_INT_TAG = "tag:yaml.org,2002:int"
_MERGE_TAG = "tag:yaml.org,2002:merge"
_Path = tuple[Any, ...]  # (parent path, key) links: the text is made only for an error


def _path_text(path: _Path | None) -> str:
    parts: list[str] = []
    while path:
        path, key = path
        parts.append(f"[{key}]" if isinstance(key, int) else f".{key}")
    return "".join(reversed(parts)).lstrip(".")


def _join(where: str, path: str) -> str:
    if not where:
        return path
    return f"{where}.{path}" if path and not path.startswith("[") else where + path


def _check_graph(loader: _BoundedLoader, root: yaml.Node) -> None:
    """Size with aliases expanded, cycles, keys and scalars of the composed graph; no recursion."""
    max_nodes = limit("yaml_nodes")
    size: dict[int, int] = {}  # expanded size of each finished node
    active: set[int] = set()  # the nodes on the current path from the root: seeing one again is a cycle
    stack: list[tuple[yaml.Node, _Path | None, list[int] | None]] = [(root, None, None)]
    while stack:
        node, path, finished = stack.pop()
        ident = id(node)
        if finished is not None:
            active.discard(ident)
            size[ident] = 1 + sum(size[c] for c in finished)
            check_limit("yaml_nodes", size[ident], _path_text(path))
            continue
        if ident in size:
            continue
        if ident in active:
            raise InputError(_path_text(path), "recursive alias (a value that contains itself)")
        if isinstance(node, yaml.ScalarNode):
            _construct_scalar(loader, node, path)
            size[ident] = 1
            continue
        children = _children(loader, node, path)
        if len(children) > max_nodes:
            raise over_limit("yaml_nodes", _path_text(path), len(children))
        active.add(ident)
        stack.append((node, path, [id(child) for child, _ in children]))
        stack.extend((child, child_path, None) for child, child_path in reversed(children))


def _children(loader: _BoundedLoader, node: yaml.Node, path: _Path | None) -> list[tuple[yaml.Node, _Path | None]]:
    """Entries of a sequence, keys and values of a mapping; complex and duplicate keys refused."""
    if isinstance(node, yaml.SequenceNode):
        return [(child, (path, i)) for i, child in enumerate(node.value)]
    children: list[tuple[yaml.Node, _Path | None]] = []
    seen: dict[Any, int] = {}
    for key_node, value_node in node.value:
        line = key_node.start_mark.line + 1
        if not isinstance(key_node, yaml.ScalarNode):
            raise InputError(_path_text(path), f"complex (non-scalar) mapping key at line {line}; keys must be names")
        if key_node.tag == _MERGE_TAG:  # a merge: its value is spliced in at construction (PyYAML's flatten_mapping)
            children.append((value_node, (path, "<<")))
            continue
        key = _construct_scalar(loader, key_node, path)
        try:
            if key in seen:
                raise InputError(_path_text((path, key)), f"duplicate key (line {line}), first at line {seen[key]}")
            seen[key] = line
        except TypeError:  # unhashable: construction refuses it with its own message
            pass
        children += [(key_node, (path, key)), (value_node, (path, key))]
    return children


def _construct_scalar(loader: _BoundedLoader, node: yaml.ScalarNode, path: _Path | None) -> Any:
    """The value of a scalar (cached by the loader for construction), or InputError at its path."""
    line = node.start_mark.line + 1
    if node.tag == _INT_TAG and len(node.value) > MAX_INT_CHARS:
        raise InputError(_path_text(path), f"integer of {len(node.value):,} characters is too large (line {line})")
    if node.tag == _MERGE_TAG:
        raise InputError(_path_text(path), f"a merge (<< or !!merge) is allowed only as a mapping key whose "
                                           f"value is a mapping or a list of mappings (line {line})")
    try:
        return loader.construct_object(node, deep=True)  # type: ignore[no-untyped-call]
    except yaml.YAMLError:
        raise
    except Exception as exc:  # noqa: BLE001 - PyYAML's constructors fail on bad text with any type
        raise InputError(_path_text(path), _bad_scalar(node, line, exc)) from None


def _bad_scalar(node: yaml.ScalarNode, line: int, exc: Exception) -> str:
    """Why a tagged scalar has no value: ``'maybe' is not a valid !!bool`` (and the reason, if it has one)."""
    tag = node.tag.replace("tag:yaml.org,2002:", "!!")
    reason = f": {exc}" if isinstance(exc, (ValueError, OverflowError)) and str(exc) else ""
    return f"cannot read the value at line {line}: {shown(node.value)} is not a valid {clean(tag)}{reason}"
