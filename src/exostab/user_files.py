"""Reading the files a user hands to exostab: bytes in, a parsed document or a one-line error out.

Every loader of a user file (gait JSON, model TOML, reality-gap profile, optimiser config,
campaign spec, FROST YAML, campaign manifest) goes through :func:`read_text` and one of
:func:`load_json`, :func:`load_toml`, :func:`load_yaml`. They

- refuse what is not a readable regular file, or is larger than :data:`MAX_FILE_BYTES`, before
  reading it;
- read bytes and decode them as UTF-8 (a leading byte-order mark is allowed), so binary content
  is a :class:`~exostab.errors.ConfigError` naming the file and the offset of the first bad byte,
  not a ``UnicodeDecodeError`` traceback;
- turn the parser's errors, including its ``RecursionError`` on absurdly deep nesting, into one
  line;
- bound the parsed document (:func:`check_document`): at most :data:`MAX_DEPTH` levels of
  nesting and :data:`MAX_NODES` values, counted as a reader walking the document sees them (a
  YAML alias repeated a million times counts a million times), and no self-containing YAML
  alias, so no later traversal, error message or NumPy conversion can recurse or loop without
  bound.

Nothing here evaluates the content: JSON and TOML have no executable constructs, and YAML is
read with ``yaml.safe_load`` (plain data only; a ``!!python/...`` tag is an error).
"""

from __future__ import annotations

import json
import stat
import tomllib
from pathlib import Path
from typing import Any

from exostab.errors import ConfigError

MAX_FILE_BYTES = 64 * 2**20
"""Largest user file read [bytes]. The shipped gait files, the largest user files, are
≈ 0.1 MB (an optimised gait with every collocation node); 64 MiB leaves room for gaits of
hundreds of intervals while keeping a mistaken ``--gait /dev/zero``-like input harmless."""

MAX_DEPTH = 32
"""Deepest nesting of lists and tables accepted. Gait files nest 4 levels (``nodes.x`` rows);
model TOML 4 (``body[i].joint.axis``); the free-form ``provenance`` tables keep a few more."""

MAX_NODES = 10_000_000
"""Most values (numbers, strings, lists, tables) in one document, with YAML aliases expanded.
A 64 MiB JSON file of numbers holds at most ≈ 3·10⁷ small ones; real files hold < 10⁵."""


def read_text(path: str | Path, what: str) -> str:
    """The text of the user file ``path``; ``what`` names it in errors (``gait``, ``model``...).

    Raises :class:`ConfigError` (one line) when the path is missing, not a regular file, larger
    than :data:`MAX_FILE_BYTES`, unreadable or not UTF-8.
    """
    path = Path(path)
    try:
        status = path.stat()
    except FileNotFoundError:
        raise ConfigError(f"{what}: no such file {str(path)!r}") from None
    except OSError as error:
        raise ConfigError(f"{what}: cannot read {str(path)!r} ({error.strerror or error})") from None
    if not stat.S_ISREG(status.st_mode):
        raise ConfigError(f"{what}: expected a file, got {str(path)!r} (not a regular file)")
    if status.st_size > MAX_FILE_BYTES:
        raise ConfigError(
            f"{what}: {str(path)!r} is {status.st_size / 2**20:.0f} MiB, expected at most "
            f"{MAX_FILE_BYTES // 2**20} MiB"
        )
    try:
        with path.open("rb") as stream:
            content = stream.read(MAX_FILE_BYTES + 1)
    except OSError as error:
        raise ConfigError(f"{what}: cannot read {str(path)!r} ({error.strerror or error})") from None
    if len(content) > MAX_FILE_BYTES:  # grew since stat()
        raise ConfigError(f"{what}: {str(path)!r} is larger than {MAX_FILE_BYTES // 2**20} MiB")
    return decode_text(content, str(path))


def decode_text(content: bytes, source: str) -> str:
    """``content`` decoded as UTF-8 (an optional leading BOM dropped); ``source`` names it in the
    one-line :class:`ConfigError` of binary content (with the offset of the first bad byte)."""
    try:
        text = content.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise ConfigError(
            f"{source}: not a UTF-8 text file (byte 0x{content[error.start]:02x} at offset {error.start})"
        ) from None
    if "\x00" in text:
        raise ConfigError(f"{source}: not a text file (NUL byte at offset {text.index(chr(0))})")
    return text


def _children(value: Any) -> list[Any]:
    items = value.values() if isinstance(value, dict) else value
    return [item for item in items if isinstance(item, dict | list | tuple)]


def check_document(document: Any, source: str) -> Any:
    """``document`` unchanged if it nests at most :data:`MAX_DEPTH` levels and holds at most
    :data:`MAX_NODES` values with shared (YAML alias) parts counted each time they appear, and
    no part contains itself; else a one-line :class:`ConfigError`.

    Iterative, and linear in the number of distinct containers: the expanded size and depth of
    each container is computed once (post-order, memoised by identity), so an alias bomb of
    10⁹ expanded values is measured in microseconds."""
    measured: dict[int, tuple[int, int]] = {}  # id → (values, depth) of a finished container
    in_progress: set[int] = set()
    stack: list[tuple[Any, bool]] = [(document, False)]
    while stack:
        value, children_done = stack.pop()
        if not isinstance(value, dict | list | tuple) or (not children_done and id(value) in measured):
            continue
        children = _children(value)
        if not children_done:
            in_progress.add(id(value))
            stack.append((value, True))
            for child in children:
                if id(child) in in_progress:
                    raise ConfigError(f"{source}: a part of the document contains itself (recursive alias)")
                stack.append((child, False))
            continue
        in_progress.discard(id(value))
        scalars = len(value) - len(children)
        values = 1 + scalars + sum(measured[id(child)][0] for child in children)
        depth = 1 + max((measured[id(child)][1] for child in children), default=0)
        if depth > MAX_DEPTH:
            raise ConfigError(f"{source}: nested deeper than {MAX_DEPTH} levels")
        if values > MAX_NODES:
            raise ConfigError(
                f"{source}: expected at most {MAX_NODES} values, got more (YAML aliases included)"
            )
        measured[id(value)] = (values, depth)
    return document


def parse_json(text: str, source: str) -> Any:
    """Parsed JSON text; NaN and ±Infinity literals, deep nesting and syntax errors are one-line
    :class:`ConfigError` s naming ``source``."""

    def refuse_constant(name: str) -> Any:
        raise ConfigError(f"{source}: not valid JSON ({name} is not a JSON number)")

    try:
        document = json.loads(text, parse_constant=refuse_constant)
    except json.JSONDecodeError as error:
        raise ConfigError(f"{source}: not valid JSON ({error.msg} at line {error.lineno})") from None
    except RecursionError:
        raise ConfigError(f"{source}: nested deeper than {MAX_DEPTH} levels") from None
    return check_document(document, source)


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """Parsed TOML text; errors as for :func:`parse_json`."""
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{source}: not valid TOML ({str(error).splitlines()[0]})") from None
    except RecursionError:
        raise ConfigError(f"{source}: nested deeper than {MAX_DEPTH} levels") from None
    return check_document(document, source)


def _bounded_safe_loader(source: str) -> type:
    """PyYAML's SafeLoader (plain data only) whose composer stops at :data:`MAX_DEPTH` levels
    instead of recursing until Python's recursion limit (slow: ≈ 1.5 s per file)."""
    import yaml

    class BoundedSafeLoader(yaml.SafeLoader):
        depth = 0

        def compose_node(self, parent: Any, index: Any) -> Any:
            self.depth += 1
            try:
                if self.depth > MAX_DEPTH + 1:  # + 1: the document node itself
                    raise ConfigError(f"{source}: nested deeper than {MAX_DEPTH} levels")
                return super().compose_node(parent, index)
            finally:
                self.depth -= 1

    return BoundedSafeLoader


def parse_yaml(text: str, source: str) -> Any:
    """Parsed YAML text, plain data only (``yaml.SafeLoader``); errors as for :func:`parse_json`."""
    import yaml

    try:
        # SafeLoader only: a user file must never be able to construct Python objects.
        document = yaml.load(text, Loader=_bounded_safe_loader(source))
    except yaml.YAMLError as error:
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{source}: not valid YAML ({problem}{where})") from None
    except RecursionError:
        raise ConfigError(f"{source}: nested deeper than {MAX_DEPTH} levels") from None
    return check_document(document, source)


def load_json(path: str | Path, what: str) -> Any:
    """The parsed JSON file ``path`` (see :func:`read_text` and :func:`parse_json`)."""
    return parse_json(read_text(path, what), str(path))


def load_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The parsed TOML file ``path`` (see :func:`read_text` and :func:`parse_toml`)."""
    return parse_toml(read_text(path, what), str(path))
