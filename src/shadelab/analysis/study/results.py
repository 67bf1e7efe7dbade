"""Results on disk: an append-only JSON-lines journal while a study runs, one Parquet table at the end.

The journal (``journal.jsonl`` in the output folder) gets one line per finished task, written and
flushed (``os.fsync``) by the client as the task finishes, so a killed run loses at most the tasks
still running. A line cut short by a kill is not valid JSON and is ignored on reading; the task it
belonged to is simply run again. JSON keeps floats exactly (shortest round-trip repr), so the table
holds the numbers the worker computed, bit for bit.

:func:`consolidate` writes ``results.parquet`` (pyarrow) from the journal — the last row per task
id, in task order — with the study's metadata (command, date, versions, CPU, the spec) in the file's
schema metadata under ``b"shadelab_study"``.
"""

from __future__ import annotations

import json
import os
import platform
from datetime import UTC, datetime
from pathlib import Path

from shadelab.errors import ShadelabError
from shadelab.machine import cpu_summary

__all__ = ["Journal", "consolidate", "fits_by_model", "fitted_model", "load_results", "metadata",
           "shipped_results"]

JOURNAL = "journal.jsonl"
TABLE = "results.parquet"


class Journal:
    """The append-only record of finished tasks of one output folder."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / JOURNAL

    def rows(self) -> list[dict]:
        if not self.path.exists():
            return []
        out = []
        with open(self.path, encoding="utf-8") as fh:
            for line in fh:
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue  # the last line of a killed run, cut short: its task runs again
                if isinstance(row, dict) and "id" in row:
                    out.append(row)
        return out

    def done(self) -> set[str]:
        return {r["id"] for r in self.rows()}

    def append(self, row: dict) -> None:
        # A cut line (from a kill) may end the file without a newline: start on a fresh line then.
        with open(self.path, "a+b") as fh:
            fh.seek(0, os.SEEK_END)
            if fh.tell():
                fh.seek(-1, os.SEEK_END)
                if fh.read(1) != b"\n":
                    fh.write(b"\n")
            fh.write((json.dumps(row, sort_keys=True) + "\n").encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())


def metadata(command: str, spec_json: str, workers: str) -> dict:
    """What the results file records about how it was made."""
    from importlib.metadata import version

    vers = {}
    for pkg in ("shadelab", "numpy", "scipy", "numba", "dask", "distributed", "pyarrow"):
        try:
            vers[pkg] = version(pkg)
        except Exception:  # noqa: BLE001 — a package missing from the metadata is reported as such
            vers[pkg] = "?"
    return {"command": command, "date": datetime.now(UTC).isoformat(timespec="seconds"),
            "python": platform.python_version(), "versions": vers, "cpu": cpu_summary(), "workers": workers,
            "spec": json.loads(spec_json)}


def consolidate(folder: Path, order: list[str], meta: dict) -> Path:
    """Write ``results.parquet`` from the journal: last row per id, in ``order``; atomic rename."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    latest = {r["id"]: r for r in Journal(folder).rows()}
    rows = [latest[i] for i in order if i in latest]
    table = pa.Table.from_pylist(rows)
    table = table.replace_schema_metadata({b"shadelab_study": json.dumps(meta).encode("utf-8")})
    path = Path(folder) / TABLE
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


#: the last file :func:`load_results` read: ((path, size, modification time), rows, metadata), replaced
#: whole (a thread that reads it meanwhile sees the old entry or the new one)
_last_read: tuple = (None, [], {})


def load_results(path) -> tuple[list[dict], dict]:
    """Rows (list of dicts) and metadata of a results file (``results.parquet``, or a folder holding it).

    The file last read is kept while its size and modification time stay the same (a report reads the
    shipped file three times: 50 ms each after the first); each call gets its own copies of the rows and
    the metadata, which the caller may change."""
    import copy

    path = Path(path)
    if path.is_dir():
        path = path / TABLE
    try:
        st = path.stat()
    except OSError:
        raise ShadelabError(f"study results: no such file {path}") from None
    global _last_read
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    last = _last_read
    if last[0] != key:
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(path)
        except Exception as exc:  # noqa: BLE001 — any unreadable file is the user's wrong path
            raise ShadelabError(f"study results: {path} is not a Parquet results file ({exc})") from None
        meta = json.loads((table.schema.metadata or {}).get(b"shadelab_study", b"{}"))
        last = _last_read = (key, table.to_pylist(), meta)
    return [dict(r) for r in last[1]], copy.deepcopy(last[2])


def shipped_results() -> Path:
    """The results file shipped in the package (``make study`` regenerates it)."""
    from importlib import resources

    return Path(str(resources.files("shadelab") / "data" / "study" / TABLE))


def fits_by_model(rows, loss: str | None = None) -> dict[str, dict[str, dict]]:
    """{model label: {material: row}} of the successful fits of ``rows`` under ``loss`` (default: the
    loss of the first fit row)."""
    fits = [r for r in rows if r["kind"] == "fit" and not r["error"]]
    if loss is None and fits:
        loss = fits[0]["loss"]
    out: dict = {}
    for r in fits:
        if r["loss"] == loss:
            out.setdefault(r["model"], {})[r["material"]] = r
    return out


def fitted_model(row):
    """The model a fit row fitted: its family with the row's options and fitted parameters."""
    from shadelab.models.registry import get_model

    return get_model(row["family"], **json.loads(row["options"] or "{}"), **json.loads(row["params"]))
