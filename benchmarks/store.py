"""The results store: SQLite, one row per computation (method, config, checkpoint, case, input, extraction).

A computation's key is a hash of everything that determines it; the experiments and method labels
that show it are a join table beside it, so a result two tables share is computed and stored once,
and a rerun skips what is stored.  A killed run (one transaction per row, WAL journal) loses at
most the row in flight and never duplicates one.

A label shows one computation per case: when it is shown with a new one (a republished model, a
changed config) on a shape and input it already had, the last shown is current and the earlier one
is kept, not shown, for a run that comes back to it.
"""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

SCHEMA = """
CREATE TABLE IF NOT EXISTS results (
    key TEXT PRIMARY KEY,
    registered TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    config TEXT NOT NULL,
    checkpoint_hash TEXT NOT NULL,
    dataset TEXT NOT NULL,
    category TEXT NOT NULL,
    shape_id TEXT NOT NULL,
    input TEXT NOT NULL,
    status TEXT NOT NULL,
    error TEXT NOT NULL,
    metrics TEXT NOT NULL,
    timings TEXT NOT NULL,
    mesh_path TEXT NOT NULL,
    provenance TEXT NOT NULL,
    created TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS shown (
    experiment TEXT NOT NULL,
    label TEXT NOT NULL,
    key TEXT NOT NULL REFERENCES results (key),
    PRIMARY KEY (experiment, label, key)
);
CREATE INDEX IF NOT EXISTS shown_by_key ON shown (key);
"""

# Before the join table, one results row per (experiment, label) held a copy of its computation, and
# a `content` table mapped each computation's hash to the first such row.
_MIGRATE_V1 = """
ALTER TABLE results RENAME TO results_v1;
{schema}
INSERT OR IGNORE INTO results
    SELECT COALESCE(c.content_key, r.key), '', r.config_hash, r.config, r.checkpoint_hash, r.dataset, r.category,
           r.shape_id, r.input, r.status, r.error, r.metrics, r.timings, r.mesh_path, r.provenance, r.created
    FROM results_v1 AS r LEFT JOIN content AS c ON c.key = r.key ORDER BY r.rowid;
INSERT OR IGNORE INTO shown
    SELECT r.experiment, r.method, COALESCE(c.content_key, r.key)
    FROM results_v1 AS r LEFT JOIN content AS c ON c.key = r.key;
DROP TABLE results_v1;
DROP TABLE content;
DROP INDEX IF EXISTS by_experiment;
"""


@dataclass(frozen=True)
class ResultRow:
    """One scored reconstruction as an experiment shows it.

    key: the hash of the computation (the same for every experiment and label that shows it);
    experiment, method: where it is shown: the setting and the method label (e.g. 'nkf-1k');
    registered: the registered method that computed it ('' in rows migrated from the first schema).
    status: 'ok' | 'failed' (error says why; metrics are the empty scores).
    """

    key: str
    experiment: str
    method: str
    config_hash: str
    config: dict[str, Any]
    checkpoint_hash: str
    dataset: str
    category: str
    shape_id: str
    input: dict[str, Any]
    status: str
    error: str
    metrics: dict[str, float]
    timings: dict[str, float]
    mesh_path: str
    provenance: dict[str, Any] = field(default_factory=dict)
    created: str = ""
    registered: str = ""


_JSON_FIELDS = ("config", "input", "metrics", "timings", "provenance")
_SHOWN = ("experiment", "method")  # ResultRow fields that come from the `shown` join, not from `results`


class ResultStore:
    """Thin facade over the SQLite file at ``path``: computations in ``results``, where they are shown in ``shown``."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, timeout=60)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        columns = {r[1] for r in self._db.execute("PRAGMA table_info(results)")}
        if "experiment" in columns:  # the first schema: migrate in one transaction
            self._db.executescript("BEGIN;" + _MIGRATE_V1.format(schema=SCHEMA) + "COMMIT;")
        self._db.executescript(SCHEMA)

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def has(self, key: str, experiment: str | None = None, method: str | None = None) -> bool:
        """Whether computation ``key`` is stored (and, given them, shown in ``experiment`` as ``method``)."""
        if experiment is None:
            return self._db.execute("SELECT 1 FROM results WHERE key = ?", (key,)).fetchone() is not None
        return self._db.execute("SELECT 1 FROM shown WHERE experiment = ? AND label = ? AND key = ?",
                                (experiment, method, key)).fetchone() is not None

    def show(self, key: str, experiment: str, method: str) -> bool:
        """Show the stored computation ``key`` in ``experiment`` as ``method``, as the current one of its case
        (the last shown); False if it already was shown there."""
        with self._db:
            again = self._db.execute("DELETE FROM shown WHERE experiment = ? AND label = ? AND key = ?",
                                     (experiment, method, key)).rowcount
            self._db.execute("INSERT INTO shown (experiment, label, key) VALUES (?, ?, ?)", (experiment, method, key))
        return again == 0

    def put(self, row: ResultRow) -> bool:
        """Store ``row``'s computation and where it is shown, in one transaction; False if both were stored."""
        values = {name: getattr(row, name) for name in ResultRow.__dataclass_fields__ if name not in _SHOWN}
        for name in _JSON_FIELDS:
            values[name] = json.dumps(values[name], sort_keys=True)
        columns = ", ".join(values)
        marks = ", ".join("?" for _ in values)
        with self._db:
            new = self._db.execute(f"INSERT OR IGNORE INTO results ({columns}) VALUES ({marks})",
                                   tuple(values.values())).rowcount
            new += self._db.execute("INSERT OR IGNORE INTO shown (experiment, label, key) VALUES (?, ?, ?)",
                                    (row.experiment, row.method, row.key)).rowcount
        return new > 0

    def rows(self, experiment: str | None = None, method: str | None = None, superseded: bool = False) -> list[ResultRow]:
        """Stored rows as shown, optionally filtered, in a stable order: per experiment, label and case (dataset,
        category, shape, input) the current one, the last shown (``superseded``: every row ever shown)."""
        # rowid orders `shown`: show() re-inserts a computation it makes current
        query = ("SELECT s.experiment, s.label AS method, r.*, ROW_NUMBER() OVER (PARTITION BY s.experiment, s.label, "
                 "r.dataset, r.category, r.shape_id, r.input ORDER BY s.rowid DESC) AS newer "
                 "FROM shown AS s JOIN results AS r ON r.key = s.key")
        clauses, args = [], []
        if experiment is not None:
            clauses.append("s.experiment = ?")
            args.append(experiment)
        if method is not None:
            clauses.append("s.label = ?")
            args.append(method)
        if clauses:
            query += " WHERE " + " AND ".join(clauses)
        query = f"SELECT * FROM ({query}){'' if superseded else ' WHERE newer = 1'} ORDER BY experiment, method, category, shape_id, key"
        cursor = self._db.execute(query, args)
        names = [d[0] for d in cursor.description]
        out = []
        for record in cursor.fetchall():
            values = dict(zip(names, record))
            del values["newer"]
            for name in _JSON_FIELDS:
                values[name] = json.loads(values[name])
            out.append(ResultRow(**values))
        return out
