"""Reading and writing avalanche tables (CSV or Parquet) with their metadata.

CSV tables get a JSON sidecar ``<file>.meta.json``; Parquet tables carry the
metadata in the file's schema under the key ``drumflow``. Writes are atomic: the
data go to a temporary file in the target folder that is renamed over the target
only when complete, so a failed write leaves nothing half-written behind.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from .model import ParameterError

if TYPE_CHECKING:  # pandas is imported where a table is read or written, not on import
    import pandas as pd

__all__ = [
    "FORMATS",
    "table_format",
    "check_output_path",
    "write_table",
    "read_table",
    "write_json_atomic",
    "to_jsonable",
]

FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


def table_format(path: str | os.PathLike) -> str:
    """``"csv"`` or ``"parquet"`` from the file's suffix, else :class:`ParameterError`."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ParameterError(
            f"output file {str(path)!r}: unknown format {suffix or '(no suffix)'!r}; use .csv or .parquet"
        )
    return FORMATS[suffix]


def _check_writable_dir(path: Path) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(f"output file {str(path)!r}: folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise ParameterError(f"output file {str(path)!r}: folder {str(parent)!r} is not writable")
    if path.is_dir():
        raise ParameterError(f"output file {str(path)!r} is a folder")


def check_output_path(path: str | os.PathLike, *, table: bool = True) -> Path:
    """Fail early (before any computing) if ``path`` cannot be written or has an unknown suffix."""
    p = Path(path)
    if table:
        table_format(p)
    _check_writable_dir(p)
    return p


def _atomic(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent if str(path.parent) else ".")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise ParameterError(f"could not write {str(path)!r}: {exc.strerror or exc}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_json_atomic(path: str | os.PathLike, obj) -> None:
    """Write ``obj`` as JSON to ``path`` atomically."""
    p = Path(path)
    _check_writable_dir(p)

    def w(tmp: str) -> None:
        with open(tmp, "w") as fh:
            json.dump(to_jsonable(obj), fh, indent=2, allow_nan=False)
            fh.write("\n")

    _atomic(p, w)


def write_table(path: str | os.PathLike, table: pd.DataFrame, metadata: dict) -> list[Path]:
    """Write the avalanche table and its metadata; return the files written.

    Raises
    ------
    ParameterError
        For an unknown suffix or a path that cannot be written.
    """
    p = check_output_path(path)
    fmt = table_format(p)
    meta_json = json.dumps(to_jsonable(metadata), allow_nan=False, default=str)
    if fmt == "csv":
        side = p.with_name(p.name + ".meta.json")
        _atomic(p, lambda tmp: table.to_csv(tmp, index=False, float_format="%.17g"))
        _atomic(side, lambda tmp: Path(tmp).write_text(meta_json + "\n"))
        return [p, side]

    import pyarrow as pa
    import pyarrow.parquet as pq

    def w(tmp: str) -> None:
        tab = pa.Table.from_pandas(table, preserve_index=False)
        tab = tab.replace_schema_metadata({**(tab.schema.metadata or {}), b"drumflow": meta_json.encode()})
        pq.write_table(tab, tmp)

    _atomic(p, w)
    return [p]


def read_table(path: str | os.PathLike) -> tuple[pd.DataFrame, dict]:
    """Read an avalanche table written by :func:`write_table` (or any CSV/Parquet with its columns)."""
    p = Path(path)
    fmt = table_format(p)
    if not p.is_file():
        raise ParameterError(f"input file {str(p)!r} does not exist")
    import pandas as pd

    try:
        if fmt == "csv":
            table = pd.read_csv(p)
            side = p.with_name(p.name + ".meta.json")
            meta = json.loads(side.read_text()) if side.is_file() else {}
        else:
            import pyarrow.parquet as pq

            tab = pq.read_table(p)
            raw = (tab.schema.metadata or {}).get(b"drumflow")
            meta = json.loads(raw) if raw else {}
            table = tab.to_pandas()
    except (OSError, ValueError) as exc:
        raise ParameterError(f"could not read {str(p)!r}: {exc}") from None
    return table, meta


def to_jsonable(obj):
    """JSON-ready copy: mappings, sequences, arrays and DataFrames (as lists of records) recursively,
    numpy scalars to Python numbers, non-finite floats to ``None``."""
    import math
    from collections.abc import Mapping

    import numpy as np

    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    pd = sys.modules.get("pandas")  # not imported: obj cannot be a DataFrame
    if pd is not None and isinstance(obj, pd.DataFrame):
        return [to_jsonable(r) for r in obj.to_dict(orient="records")]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj
