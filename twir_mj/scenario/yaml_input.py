"""Bounded, strict reading of a YAML file: whatever the bytes, plain data or one `ScenarioError`.

`read_yaml(path)` returns the file's single document as Python data (dicts, lists, str, int,
float, bool, None, …), or raises `ScenarioError(path, where, expected)` with a short one-line
reason. Every stage is bounded before the next one runs, so no input costs more than about a
second or more than some tens of megabytes:

1. the file: a regular file (a FIFO, a device or a directory is refused from its `fstat`, after
   an `open` that cannot block), at most MAX_BYTES, UTF-8 (a leading BOM is allowed);
2. the event stream (libyaml's parser when PyYAML has it): at most MAX_DEPTH levels of nesting,
   MAX_NODES nodes and MAX_SCALAR_CHARS characters in one value — checked *before* the
   composer, which recurses once per level;
3. the composed node graph, with aliases expanded (a memoised walk of the DAG, so an alias bomb
   costs its size, not its expansion): at most MAX_NODES nodes and MAX_DEPTH levels, no alias
   inside its own anchor, no key twice in one mapping (YAML's merge key `<<` excepted);
4. construction with PyYAML's safe constructor (no Python objects); a value it cannot build
   (`2001-02-30`, an integer of more than 4300 digits, `!!float abc`) names its line.

PyYAML's constructor shares aliased objects, so the data is cheap; it is what walks it after
(validation, an error message's repr) that would pay for the expansion — hence step 3.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from twir_mj.errors import ScenarioError
from twir_mj.readers import read_bounded

__all__ = [
    "read_yaml",
    "parse_yaml",
    "display_source",
    "one_line",
    "LOADERS",
    "MAX_BYTES",
    "MAX_NODES",
    "MAX_DEPTH",
    "MAX_SCALAR_CHARS",
]

MAX_BYTES = 256 * 1024
"""Largest scenario file [bytes]. The shipped ones are under 2 KB. The time goes with the nodes
(MAX_NODES) more than the bytes: 256 KiB of long strings reads in 0.4 s."""
MAX_NODES = 20_000
"""Most YAML nodes (scalars, lists, mappings, keys counted), aliases expanded. A scenario has
about a hundred; at the bound, reading and validating the worst file takes about 0.6 s on a
loaded 2-core machine (100,000 took 3.4 s, the time being linear in the nodes)."""
MAX_DEPTH = 32
"""Most levels of nesting, aliases expanded: the schema's deepest value (controller.gain.K[i][j])
sits at level 6."""
MAX_SCALAR_CHARS = 10_000
"""Longest single value [characters] (a description; a number has a few dozen)."""

_MERGE = "tag:yaml.org,2002:merge"
_BREAKS = str.maketrans({c: " " for c in "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"})


def one_line(text: str, limit: int = 160) -> str:
    """`text` without line breaks (what str.splitlines splits on), cut to `limit` characters."""
    text = text.translate(_BREAKS)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def display_source(path: str | Path) -> str:
    """A path as an error line shows it: as given, or its repr when it has unprintable characters."""
    text = str(path)
    return text if text.isprintable() else ascii(text)


def _fail(source: str, where: str, expected: str) -> ScenarioError:
    """The error of the file `source` at `where`, both cut to one short line."""
    return ScenarioError(source, one_line(where, 80), one_line(expected))


def _read_bounded(path: Path, source: str) -> bytes:
    """At most MAX_BYTES of a regular file; an error for anything else (never blocks on a FIFO)."""
    return read_bounded(path, MAX_BYTES, lambda key, expected: _fail(source, key, expected),
                        limit_text=f"expected at most {MAX_BYTES // 1024} KiB (a scenario is a few KB)")


def _decode(data: bytes, source: str) -> str:
    """The file's text (UTF-8, a leading BOM dropped); an error naming the line of the first bad byte."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        bad = data[exc.start : exc.start + 1].hex()
        raise _fail(source, f"line {line}", f"expected UTF-8 text (byte 0x{bad} at offset {exc.start} is not)") from None


class _Safe:
    """Mixed into a safe loader: every value the constructor cannot build becomes a marked error."""

    def construct_object(self, node: Node, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep)  # type: ignore[misc]
        except yaml.YAMLError:
            raise
        except (ValueError, TypeError, ArithmeticError, LookupError) as exc:
            reason = one_line(str(exc), 60) or type(exc).__name__
            raise yaml.constructor.ConstructorError(None, None, f"cannot build this value: {reason}", node.start_mark) from None


class _PyLoader(_Safe, yaml.SafeLoader):
    """PyYAML's pure-Python safe loader."""


LOADERS: dict[str, type] = {"python": _PyLoader}
"""The parsers available: "libyaml" (PyYAML's C binding, 5-10× faster) when built, and "python"."""
if getattr(yaml, "__with_libyaml__", False):

    class _CLoader(_Safe, yaml.CSafeLoader):
        """libyaml's parser and composer, PyYAML's safe constructor."""

    LOADERS["libyaml"] = _CLoader
DEFAULT_PARSER = "libyaml" if "libyaml" in LOADERS else "python"

YAML12_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
"""Floats as YAML 1.2 (and a user) writes them: PyYAML's YAML 1.1 rule reads `1e-3` and `1e300`
(no dot) as strings, which the strict schema would then refuse as "not a number"."""
for _loader in LOADERS.values():
    _loader.add_implicit_resolver("tag:yaml.org,2002:float", YAML12_FLOAT, list("-+0123456789."))
_Loader = Any  # either loader class's instances


def _line(mark: Any) -> str:
    """Where a YAML mark points, as an error's key: `line N` (1-based), or (file) without a mark."""
    return f"line {mark.line + 1}" if mark is not None else "(file)"


def _yaml_error(exc: yaml.YAMLError, source: str) -> ScenarioError:
    """PyYAML's error as one line: where it is and what was wrong."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None)
    if isinstance(exc, yaml.reader.ReaderError):
        ch = exc.character
        code = f"#x{ord(ch):04x}" if isinstance(ch, str) else f"0x{ch:02x}" if isinstance(ch, int) else "?"
        return _fail(source, "(file)", f"expected YAML text (character {code} at position {exc.position} is not allowed)")
    detail = f" ({one_line(str(problem), 80)})" if problem else ""
    return _fail(source, _line(mark), f"expected valid YAML{detail}")


def _check_events(text: str, source: str, loader_class: type) -> None:
    """Nesting, node count and value length, from the parser's events (no recursion)."""
    loader = loader_class(text)
    depth = nodes = 0
    try:
        while loader.check_event():
            event = loader.get_event()
            if isinstance(event, yaml.NodeEvent):
                nodes += 1
                if nodes > MAX_NODES:
                    raise _fail(source, _line(event.start_mark), f"expected at most {MAX_NODES} values in the file")
                if isinstance(event, yaml.CollectionStartEvent):
                    depth += 1
                    if depth > MAX_DEPTH:
                        raise _fail(source, _line(event.start_mark), f"expected at most {MAX_DEPTH} levels of nesting")
                elif isinstance(event, yaml.ScalarEvent) and len(event.value) > MAX_SCALAR_CHARS:
                    raise _fail(source, _line(event.start_mark), f"expected a value of at most {MAX_SCALAR_CHARS} characters")
            elif isinstance(event, yaml.CollectionEndEvent):
                depth -= 1
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, source) from None
    finally:
        loader.dispose()


def _key_text(node: Node) -> str:
    """A mapping key as an error's location shows it: printable and at most 40 characters."""
    value = node.value if isinstance(node, ScalarNode) else f"<{node.id}>"
    text = str(value)
    return text if text.isprintable() and len(text) <= 40 else ascii(text[:37]) + "…"


def _check_graph(root: Node, loader: _Loader, source: str) -> None:
    """Aliases expanded: at most MAX_NODES nodes, MAX_DEPTH levels, no cycle, no duplicate key.

    A memoised walk of the node DAG: each node is visited once, its expanded size and height
    kept; the recursion never goes deeper than MAX_DEPTH + 1."""
    memo: dict[int, tuple[int, int]] = {}  # id(node) → (nodes with aliases expanded, height)
    active: set[int] = set()

    def where(path: list[str]) -> str:
        return ".".join(path) if path else "(top level)"

    def visit(node: Node, path: list[str], level: int) -> tuple[int, int]:
        key = id(node)
        if key in active:
            raise _fail(source, where(path), f"expected no alias inside its own anchor ({_line(node.start_mark)})")
        if key not in memo:
            if level > MAX_DEPTH:
                raise _fail(source, where(path), f"expected at most {MAX_DEPTH} levels of nesting, aliases expanded")
            active.add(key)
            size, height = 1, 0
            if isinstance(node, SequenceNode):
                for i, child in enumerate(node.value):
                    s, h = visit(child, path + [str(i)], level + 1)
                    size, height = size + s, max(height, h)
            elif isinstance(node, MappingNode):
                seen: dict[Any, int] = {}
                for key_node, value_node in node.value:
                    name = _key_text(key_node)
                    if isinstance(key_node, ScalarNode) and key_node.tag != _MERGE:
                        ident = _identity(loader, key_node)
                        if ident in seen:
                            line, first = key_node.start_mark.line + 1, seen[ident]
                            lines = f"twice on line {line}" if line == first else f"on lines {first} and {line}"
                            raise _fail(source, where(path + [name]), f"expected each key once (given {lines})")
                        seen[ident] = key_node.start_mark.line + 1
                    s1, h1 = visit(key_node, path, level + 1)
                    s2, h2 = visit(value_node, path + [name], level + 1)
                    size, height = size + s1 + s2, max(height, h1, h2)
            active.discard(key)
            memo[key] = (size, height + 1)
        size, height = memo[key]
        if size > MAX_NODES:
            raise _fail(source, where(path), f"expected at most {MAX_NODES} values with aliases expanded (got more)")
        if level - 1 + height > MAX_DEPTH:
            raise _fail(source, where(path), f"expected at most {MAX_DEPTH} levels of nesting, aliases expanded")
        return size, height

    visit(root, [], 1)


def _identity(loader: _Loader, key_node: ScalarNode) -> Any:
    """What a scalar key means (so `1` and `0x1`, `true` and `yes` are the same key)."""
    try:
        value = loader.construct_object(key_node)
        hash(value)
        return (type(value).__name__, value)
    except Exception:  # noqa: BLE001 - construction reports it later, with its line
        loader.recursive_objects.pop(key_node, None)
        return (key_node.tag, key_node.value)


def parse_yaml(text: str, source: str = "<scenario>", *, parser: str = DEFAULT_PARSER) -> Any:
    """The single YAML document of `text` as plain data, within the bounds above (ScenarioError).

    `parser`: "libyaml" or "python" (LOADERS); both give the same data and the same errors but
    for the wording of a syntax error."""
    if len(text) > MAX_BYTES:
        raise _fail(source, "(file)", f"expected at most {MAX_BYTES // 1024} KiB (a scenario is a few KB)")
    loader_class = LOADERS[parser]
    _check_events(text, source, loader_class)
    loader = loader_class(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_graph(node, loader, source)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, source) from None
    finally:
        loader.dispose()


def read_yaml(path: str | Path) -> Any:
    """The single YAML document of the file at `path`, within the bounds above (ScenarioError)."""
    source = display_source(path)
    return parse_yaml(_decode(_read_bounded(Path(path), source), source), source)
