"""The results directory of a campaign: resumable, append-only, atomic.

Layout of ``DIR``:

- ``campaign.json``: the manifest (spec hash, the canonical spec, rollouts, columns), written
  once; a later run into ``DIR`` with a spec of another hash is refused;
- ``parts/part-NNNNNN.parquet``: batches of finished rows, each written to a temporary file and
  renamed into place (a killed run leaves either a whole part or none; leftover temporaries
  are removed at the next open);
- ``.lock``: an advisory lock held while a run writes (a second concurrent run is refused;
  the kernel releases it when the process dies, even by SIGKILL).

A rerun reads the indices already present in the parts and runs only the others, so an
interrupted campaign finishes with no lost and no duplicated rows. :func:`read_results` gives
one pandas DataFrame, one row per index (the row of the latest part wins, which is how
``--retry-errors`` replaces error rows).
"""

from __future__ import annotations

import io
import json
import logging
import os
import re
from pathlib import Path
from typing import Any

from exostab import __version__
from exostab.atomic_io import leftover_temporaries, write_bytes_atomic, write_text_atomic
from exostab.campaign.rollout import BASE_COLUMNS, STATUS_OK, row_columns
from exostab.campaign.spec import CampaignSpec
from exostab.errors import ConfigError, ExostabError
from exostab.user_files import load_json

logger = logging.getLogger(__name__)

MANIFEST = "campaign.json"
PARTS = "parts"
_PART = re.compile(r"^part-(\d{6,})\.parquet$")


class CampaignBusyError(ExostabError):
    """Another run holds the results directory."""


_ARROW_TYPES = ("string", "int64", "float64", "bool")


def _arrow_schema(columns: dict[str, str]):
    import pyarrow as pa

    types = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_()}
    return pa.schema([(name, types[kind]) for name, kind in columns.items()])


def _read_part(path: Path, **options: Any):
    """A part file as a pyarrow Table; a corrupt or foreign file is a one-line ConfigError."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path, **options)
    except (pa.ArrowException, OSError, ValueError) as error:
        problem = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ConfigError(f"{path}: not a readable campaign part file ({problem[:120]})") from None


def part_paths(out_dir: Path) -> list[Path]:
    """The complete part files of ``out_dir`` in write order."""
    folder = Path(out_dir) / PARTS
    if not folder.is_dir():
        return []
    parts = [(int(m.group(1)), path) for path in folder.iterdir() if (m := _PART.match(path.name))]
    return [path for _, path in sorted(parts)]


def read_manifest(out_dir: Path | str) -> dict[str, Any]:
    """The manifest of a results directory (ConfigError when there is none)."""
    path = Path(out_dir) / MANIFEST
    if not path.is_file():
        raise ConfigError(f"{out_dir}: not a campaign results directory (no {MANIFEST})")
    manifest = load_json(path, "manifest")
    _check_manifest(manifest, path)
    return manifest


def _check_manifest(manifest: Any, path: Path) -> None:
    """The fields of a manifest that reading and reporting use, with their types (a one-line
    ConfigError naming the first bad one)."""

    def bad(key: str, expected: str) -> ConfigError:
        if key not in manifest:
            return ConfigError(f"{path}: {key}: missing (required)")
        return ConfigError(f"{path}: {key}: expected {expected}, got {str(manifest[key])[:60]}")

    if not isinstance(manifest, dict):
        raise ConfigError(f"{path}: expected a JSON object, got {type(manifest).__name__}")
    for key in ("name", "spec_hash"):
        if not isinstance(manifest.get(key), str):
            raise bad(key, "a string")
    for key in ("rollouts", "horizon_steps"):
        value = manifest.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise bad(key, "a non-negative integer")
    for key in ("variants", "parameters"):
        value = manifest.get(key)
        if not isinstance(value, list) or not all(isinstance(item, str) for item in value):
            raise bad(key, "a list of names")
    if not manifest["variants"]:
        raise bad("variants", "at least one variant")
    columns = manifest.get("columns")
    if not isinstance(columns, dict) or any(columns.get(name) != kind for name, kind in BASE_COLUMNS.items()):
        raise bad("columns", f"an object with the row columns ({', '.join(BASE_COLUMNS)}) and their types")
    if not all(kind in _ARROW_TYPES for kind in columns.values()):
        raise bad("columns", f"column types among {', '.join(_ARROW_TYPES)}")
    spec = manifest.get("spec")
    variants = spec.get("variants") if isinstance(spec, dict) else None
    if not isinstance(variants, list) or not all(
        isinstance(v, dict) and isinstance(v.get("name"), str) and isinstance(v.get("components"), str)
        for v in variants
    ):
        raise bad("spec", "the canonical spec with its variants (name, components)")


class CampaignStore:
    """Writes the rows of one campaign into ``out_dir`` (see the module docstring).

    Use as a context manager: entering creates or checks the manifest and takes the lock.
    """

    def __init__(self, out_dir: Path | str, spec: CampaignSpec) -> None:
        self.out_dir = Path(out_dir)
        self.spec = spec
        self.columns = row_columns(spec)
        self._schema = _arrow_schema(self.columns)
        self._lock_handle = None
        self._created: list[Path] = []

    def __enter__(self) -> CampaignStore:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        self.close()
        if exc_type is not None:
            self._remove_if_empty()

    def _remove_if_empty(self) -> None:
        """After a failed run into a new directory that wrote no part: remove what this store
        created (manifest, lock, ``parts``, the directory itself), so a failure leaves nothing
        behind."""
        if not self._created or part_paths(self.out_dir):
            return
        self._created, created = [], self._created
        for name in (MANIFEST, ".lock"):
            (self.out_dir / name).unlink(missing_ok=True)
        for leftover in leftover_temporaries(self.out_dir / PARTS):
            leftover.unlink(missing_ok=True)
        for folder in reversed(created):
            try:
                folder.rmdir()
            except OSError:  # not empty (someone else wrote there) or already gone: keep it
                logger.info("kept %s", folder)

    def open(self) -> None:
        """Check or create the manifest, take the lock, remove leftover temporary files."""
        manifest_path = self.out_dir / MANIFEST
        if manifest_path.is_file():
            existing = read_manifest(self.out_dir)
            if existing.get("spec_hash") != self.spec.content_hash:
                raise ConfigError(
                    f"--out {self.out_dir}: holds campaign {existing.get('name')!r} with spec hash "
                    f"{str(existing.get('spec_hash'))[:12]}, not this spec's {self.spec.short_hash} "
                    "(choose another directory or remove it)"
                )
        elif self.out_dir.exists() and any(self.out_dir.iterdir()):
            raise ConfigError(f"--out {self.out_dir}: exists and is not a campaign results directory")
        if not manifest_path.is_file():
            # A new campaign: the folders this run creates, outermost first, are removed again
            # (with the manifest and the lock) if it fails before writing a part.
            folders = (*reversed(self.out_dir.parents), self.out_dir, self.out_dir / PARTS)
            self._created = [folder for folder in folders if not folder.exists()]
        try:
            (self.out_dir / PARTS).mkdir(parents=True, exist_ok=True)
            self._lock_and_write_manifest(manifest_path)
        except BaseException:
            self.close()
            self._remove_if_empty()
            raise

    def _lock_and_write_manifest(self, manifest_path: Path) -> None:
        self._lock()
        if not manifest_path.is_file():
            manifest = {
                "name": self.spec.name,
                "spec_hash": self.spec.content_hash,
                "rollouts": self.spec.rollouts,
                "variants": [v.name for v in self.spec.variants],
                "horizon_steps": self.spec.horizon_steps,
                "parameters": [r.name for r in self.spec.sample],
                "columns": self.columns,
                "spec": self.spec.canonical(),
                "model": self.spec.model,
                "gait": self.spec.gait,
                "profile": self.spec.profile,
                "exostab_version": __version__,
            }
            write_text_atomic(manifest_path, json.dumps(manifest, indent=2, sort_keys=True) + "\n")
        for leftover in leftover_temporaries(self.out_dir / PARTS):
            # A temporary of a write killed before its rename: never a complete part.
            leftover.unlink(missing_ok=True)

    def _lock(self) -> None:
        try:
            import fcntl
        except ImportError:  # not POSIX: no protection against concurrent runs
            return
        handle = open(self.out_dir / ".lock", "a+")  # noqa: SIM115 (held until close())
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            raise CampaignBusyError(f"--out {self.out_dir}: another campaign run is writing there") from None
        self._lock_handle = handle

    def close(self) -> None:
        """Release the lock."""
        if self._lock_handle is not None:
            self._lock_handle.close()
            self._lock_handle = None

    def done_indices(self, include_errors: bool = True) -> set[int]:
        """Indices with a row in some part (``include_errors`` False: only successful ones;
        an index counts as done when its latest row is)."""
        latest: dict[int, str] = {}
        for path in part_paths(self.out_dir):
            table = _read_part(path, columns=["index", "status"])
            for index, status in zip(
                table.column("index").to_pylist(), table.column("status").to_pylist(), strict=True
            ):
                latest[index] = status
        return {index for index, status in latest.items() if include_errors or status == STATUS_OK}

    def write_part(self, rows: list[dict[str, Any]]) -> Path | None:
        """Write ``rows`` as the next part file (atomically); None when ``rows`` is empty."""
        if not rows:
            return None
        import pyarrow as pa
        import pyarrow.parquet as pq

        existing = part_paths(self.out_dir)
        number = int(_PART.match(existing[-1].name).group(1)) + 1 if existing else 0
        table = pa.Table.from_pylist([{k: row[k] for k in self.columns} for row in rows], schema=self._schema)
        buffer = io.BytesIO()
        pq.write_table(table, buffer)
        path = write_bytes_atomic(self.out_dir / PARTS / f"part-{number:06d}.parquet", buffer.getvalue())
        logger.info("wrote %s (%d rows)", path, len(rows))
        return path


def read_results(out_dir: Path | str):
    """All rows of a results directory as a pandas DataFrame, one row per index (the latest
    part's row wins), sorted by index."""
    import pandas as pd
    import pyarrow as pa

    manifest = read_manifest(out_dir)
    schema = _arrow_schema(manifest["columns"])
    parts = part_paths(Path(out_dir))
    if not parts:
        return schema.empty_table().to_pandas()
    table = pa.concat_tables([_read_part(path, schema=schema) for path in parts])
    frame: pd.DataFrame = table.to_pandas()
    frame = frame.drop_duplicates(subset="index", keep="last").sort_values("index")
    return frame.reset_index(drop=True)


def results_size(out_dir: Path | str) -> int:
    """Bytes of all part files (for messages)."""
    return sum(os.path.getsize(path) for path in part_paths(Path(out_dir)))
