"""The files of a simulation, written atomically (temporary file + rename): the per-run
table (simulation_runs.parquet, with the simulation's description in its metadata, so the
summary can be recomputed from the file alone), simulation.json and the figure."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ..gitinfo import code_version
from ..schemas import json_safe, write_json_atomic
from .engine import Simulation
from .figure import plot_simulation
from .summary import FIGURE_FILE, RUNS_FILE, describe, runs_table, summary

META_KEY = b"intentguide.simulation"


def write_table_atomic(table: pa.Table, path: Path) -> Path:
    """A Parquet file through a temporary file in the same folder and a rename."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        pq.write_table(table, tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual file mode
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def read_runs(path: str | Path) -> tuple[pa.Table, dict[str, Any]]:
    """(per-run table, the simulation's description) of a simulation_runs.parquet."""
    table = pq.read_table(path)
    meta = json.loads((table.schema.metadata or {})[META_KEY])
    return table.replace_schema_metadata(None), meta


def write_simulation(sim: Simulation, out_dir: str | Path, figure: bool = True
                     ) -> tuple[dict[str, Any], list[Path]]:
    """(simulation.json's dict, the paths written) into out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    info = describe(sim)
    table = runs_table(sim)
    doc = summary(table, info)
    doc["code_version"] = code_version()
    meta = table.replace_schema_metadata({META_KEY: json.dumps(json_safe(info)).encode()})
    paths = [write_table_atomic(meta, out / RUNS_FILE)]
    if figure:
        paths.append(plot_simulation(sim, doc, out / FIGURE_FILE))
    else:
        doc["figure"] = None
    paths.append(write_json_atomic(out / "simulation.json", json_safe(doc)))
    return doc, paths
