"""The results store: SQLite, one row per (experiment, method, config, checkpoint, case, input).

A row's key is a hash of everything that determines it, so a rerun skips
finished rows, and a killed run (one transaction per row, WAL journal) loses at
most the row in flight and never duplicates one.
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
    experiment TEXT NOT NULL,
    method TEXT NOT NULL,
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
CREATE INDEX IF NOT EXISTS by_experiment ON results (experiment, method);
CREATE TABLE IF NOT EXISTS content (
    content_key TEXT PRIMARY KEY,
    key TEXT NOT NULL
);
"""


@dataclass(frozen=True)
class ResultRow:
    """One scored reconstruction. status: 'ok' | 'failed' (error says why; metrics are the empty scores)."""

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


_JSON_FIELDS = ("config", "input", "metrics", "timings", "provenance")


class ResultStore:
    """Thin facade over the SQLite file at ``path``."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, timeout=60)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(SCHEMA)

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def has(self, key: str) -> bool:
        return self._db.execute("SELECT 1 FROM results WHERE key = ?", (key,)).fetchone() is not None

    def put(self, row: ResultRow, content_key: str | None = None) -> bool:
        """Insert ``row`` in its own transaction; False if its key was already stored.

        ``content_key`` (a hash of what was computed, without the experiment label) lets
        :meth:`find_content` hand the row to another experiment that needs the same result.
        """
        values = {name: getattr(row, name) for name in ResultRow.__dataclass_fields__}
        for name in _JSON_FIELDS:
            values[name] = json.dumps(values[name], sort_keys=True)
        columns = ", ".join(values)
        marks = ", ".join("?" for _ in values)
        with self._db:
            cursor = self._db.execute(f"INSERT OR IGNORE INTO results ({columns}) VALUES ({marks})",
                                      tuple(values.values()))
            if content_key is not None:
                self._db.execute("INSERT OR IGNORE INTO content (content_key, key) VALUES (?, ?)",
                                 (content_key, row.key))
        return cursor.rowcount == 1

    def find_content(self, content_key: str) -> ResultRow | None:
        """The stored row computed with ``content_key``, if any."""
        found = self._db.execute("SELECT key FROM content WHERE content_key = ?", (content_key,)).fetchone()
        if found is None:
            return None
        rows = self._select("SELECT * FROM results WHERE key = ?", [found[0]])
        return rows[0] if rows else None

    def rows(self, experiment: str | None = None, method: str | None = None) -> list[ResultRow]:
        """Stored rows, optionally filtered, in a stable order."""
        query, args = "SELECT * FROM results", []
        clauses = []
        if experiment is not None:
            clauses.append("experiment = ?")
            args.append(experiment)
        if method is not None:
            clauses.append("method = ?")
            args.append(method)
        if clauses:
            query += " WHERE " + " AND ".join(clauses)
        query += " ORDER BY experiment, method, category, shape_id, key"
        return self._select(query, args)

    def _select(self, query: str, args: list[Any]) -> list[ResultRow]:
        cursor = self._db.execute(query, args)
        names = [d[0] for d in cursor.description]
        out = []
        for record in cursor.fetchall():
            values = dict(zip(names, record))
            for name in _JSON_FIELDS:
                values[name] = json.loads(values[name])
            out.append(ResultRow(**values))
        return out
