"""Atomic file output: write to a temporary name beside the target, then rename."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike):
    """Yield a temporary path in the target's directory; rename onto ``target`` on success,
    delete it on failure, so a reader never sees a partial file."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are for everyone to read
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_parquet(df, target, metadata: dict | None = None) -> None:
    """Write a DataFrame to Parquet atomically, with string key-value metadata."""
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    if metadata:
        meta = dict(table.schema.metadata or {})
        meta.update({k.encode(): (v if isinstance(v, str) else json.dumps(v)).encode() for k, v in metadata.items()})
        table = table.replace_schema_metadata(meta)
    with atomic_path(target) as tmp:
        pq.write_table(table, tmp)


def save_figures(figures: dict, directory) -> list:
    """Save {file name: matplotlib Figure} as PNGs in ``directory`` atomically and return the
    paths.  The figures are ``matplotlib.figure.Figure`` objects of their own (no pyplot, so no
    global backend is chosen and nothing is left open to close)."""
    out = []
    for name, fig in figures.items():
        target = Path(directory) / name
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format="png", dpi=110)
        out.append(target)
    return out


def write_json(target, obj) -> None:
    """Write ``obj`` as indented JSON atomically."""
    import json

    with atomic_path(target) as tmp:
        tmp.write_text(json.dumps(obj, indent=2))


def json_safe(x):
    """``x`` with NaN and inf as None and numpy scalars as Python numbers, so that it is
    strict JSON (``json.dumps(..., allow_nan=False)``)."""
    import math

    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):  # a numpy scalar
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
