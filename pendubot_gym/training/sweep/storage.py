"""The sweep's Optuna storage from one URL, the same code for every backend.

* any SQLAlchemy URL: ``sqlite:///sweep.db`` (embedded, the default), ``postgresql://user@host:5432/db``
  (psycopg 3, SQLAlchemy 2's default driver for ``postgresql://``; the ``sweep`` extra installs it),
  ``mysql+pymysql://...`` (install the driver yourself): :class:`optuna.storages.RDBStorage` with
  Optuna's heartbeat. Each worker's running trial records a heartbeat every ``heartbeat`` s; a
  RUNNING trial without one for ``grace`` s is failed by the next worker
  (:func:`optuna.storages.fail_stale_trials`) and re-queued as a WAITING copy with the same
  parameters by :class:`optuna.storages.RetryHeartbeatStaleTrialCallback`.
* ``journal:<path>`` (Optuna's journal file, for file systems shared by several machines):
  :class:`optuna.storages.JournalStorage`. Optuna 5.1 implements no heartbeat for it
  (``JournalStorage`` is not a ``BaseHeartbeat``), so a killed worker's cell stays RUNNING; the
  sweep then fails it with ``sweep.py run --fail-running`` (when no worker is running) and the
  next worker re-runs it. Everything else is the same.
"""

from __future__ import annotations

import re
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = ["make_storage", "describe_url", "storage_exists", "supports_heartbeat", "refuse_memory_sqlite",
           "JOURNAL_PREFIX"]

JOURNAL_PREFIX = "journal:"
# sqlite://, sqlite:///, sqlite:///:memory:, sqlite+pysqlite://..., a URI with mode=memory
_MEMORY_SQLITE = re.compile(r"^sqlite(\+\w+)?://(/(:memory:)?)?(\?.*)?$|^sqlite(\+\w+)?://.*[?&]mode=memory(&|$)")


def refuse_memory_sqlite(url: str) -> None:
    """``ValueError`` for an in-memory SQLite URL: each connection (and each worker process) gets a
    database of its own that vanishes when it closes, so no study can be shared or found again.
    A check on the text alone (no import), so that the command line can make it first."""
    if _MEMORY_SQLITE.match(url.strip()):
        raise ValueError(f"storage {url!r} is an in-memory SQLite database, private to one connection and lost "
                         "at exit; give a file (sqlite:///study.db) or a server URL")


def describe_url(url: str) -> str:
    """The URL without its password (for messages and tables)."""
    if url.startswith(JOURNAL_PREFIX):
        return url
    from sqlalchemy.engine import make_url

    return make_url(url).render_as_string(hide_password=True)


def storage_exists(url: str) -> bool:
    """Whether the storage of ``url`` is already there: its journal or SQLite file exists (a
    server's database is taken to exist). Opening a storage creates it, so a read-only command
    asks this first and creates nothing."""
    if url.startswith(JOURNAL_PREFIX):
        return Path(url[len(JOURNAL_PREFIX):]).exists()
    from sqlalchemy.engine import make_url

    try:
        parsed = make_url(url)
    except ValueError:
        return True  # not a URL: make_storage names the problem
    if parsed.get_backend_name() != "sqlite" or parsed.database in (None, "", ":memory:"):
        return True
    return Path(parsed.database).exists()


def make_storage(url: str, heartbeat: int = 30, grace: int = 120, max_retry: int | None = 3) -> Any:
    """An Optuna storage for ``url`` (see the module docstring). ``heartbeat`` and ``grace`` (s,
    RDB only): the heartbeat interval and the silence after which a running trial is stale;
    ``max_retry``: how often a stale cell is re-queued (``None``: without end). ``ValueError``
    naming the URL when it cannot be parsed, its driver is missing or the database cannot be
    reached (the tables are created on first use)."""
    refuse_memory_sqlite(url)
    import optuna
    from optuna.storages import JournalStorage, RDBStorage, RetryHeartbeatStaleTrialCallback

    if url.startswith(JOURNAL_PREFIX):
        from optuna.storages.journal import JournalFileBackend, JournalFileOpenLock

        path = url[len(JOURNAL_PREFIX):]
        if not path:
            raise ValueError(f"storage {url!r}: give the journal file after 'journal:'")
        try:
            # the open-lock works on network file systems that lack symlinks (NFS does have them,
            # but some cluster file systems do not)
            return JournalStorage(JournalFileBackend(path, lock_obj=JournalFileOpenLock(path)))
        except OSError as exc:
            raise ValueError(f"storage {url!r}: {exc.strerror or exc}") from exc
    import sqlalchemy
    from sqlalchemy.engine import make_url

    try:
        parsed = make_url(url)
    except (sqlalchemy.exc.ArgumentError, ValueError) as exc:
        raise ValueError(f"storage {url!r} is neither an SQLAlchemy URL (sqlite:///file.db, "
                         f"postgresql://user@host/db) nor journal:<file>") from exc
    try:
        parsed.get_dialect()
    except (sqlalchemy.exc.NoSuchModuleError, ImportError) as exc:
        raise ValueError(f"storage {describe_url(url)}: no SQLAlchemy driver for {parsed.drivername!r} "
                         f"({' '.join(str(exc).split())}); pip install -e '.[sweep]' -c constraints.txt installs "
                         "the PostgreSQL one") from exc
    engine_kwargs: dict[str, Any] = {}
    if parsed.get_backend_name() == "sqlite":
        # several worker processes write one file: wait for its lock instead of failing at once
        engine_kwargs["connect_args"] = {"timeout": 60}
    else:
        engine_kwargs["pool_pre_ping"] = True  # a long cell outlives idle connections
        # a worker needs one connection at a time, plus Optuna's heartbeat thread: a small bounded
        # pool keeps many workers (and the dead connections of killed ones) under the server's limit
        engine_kwargs["pool_size"] = 2
        engine_kwargs["max_overflow"] = 2
    for attempt in range(6):
        try:
            with _quiet(optuna):
                storage = RDBStorage(url, engine_kwargs=engine_kwargs, heartbeat_interval=heartbeat,
                                     grace_period=grace,
                                     heartbeat_stale_trial_callback=RetryHeartbeatStaleTrialCallback(max_retry=max_retry))
            if parsed.get_backend_name() == "sqlite":
                _immediate_transactions(storage.engine)
            return storage
        except sqlalchemy.exc.SQLAlchemyError as exc:
            # workers started together race to create the schema (Optuna's create_all + alembic
            # stamp): the loser finds the tables there on the next try
            if not (isinstance(exc, sqlalchemy.exc.IntegrityError) or "already exists" in str(exc)):
                raise ValueError(f"storage {describe_url(url)}: cannot open the database "
                                 f"({' '.join(str(exc).split()[:40])})") from exc
            time.sleep(0.5 * (attempt + 1))
        except ImportError as exc:
            raise ValueError(f"storage {describe_url(url)}: cannot open the database "
                             f"({' '.join(str(exc).split()[:40])})") from exc
    raise ValueError(f"storage {describe_url(url)}: could not create Optuna's tables (concurrent creation)")


def _immediate_transactions(engine: Any) -> None:
    """Make every transaction on an SQLite ``engine`` take the write lock when it begins.

    Python's sqlite3 opens a transaction only at the first write, so Optuna's read-check-write of
    a WAITING trial (``set_trial_state_values(..., RUNNING)``, whose ``FOR UPDATE`` SQLite
    ignores) is not atomic between processes: two workers could pop, train and write the same
    cell (seen: 5 of 300 trials popped twice by two processes asking in a loop). ``BEGIN
    IMMEDIATE`` serialises the transactions (SQLAlchemy's recipe for pysqlite); the others wait
    for the lock (the connection's 60 s timeout). The pool is emptied so that every connection
    is made with it."""
    from sqlalchemy import event

    @event.listens_for(engine, "connect")
    def _no_implicit_transactions(dbapi_connection: Any, _record: Any) -> None:
        dbapi_connection.isolation_level = None  # SQLAlchemy's BEGIN below, not sqlite3's own

    @event.listens_for(engine, "begin")
    def _begin_immediate(connection: Any) -> None:
        connection.exec_driver_sql("BEGIN IMMEDIATE")

    engine.dispose()


def supports_heartbeat(storage: Any) -> bool:
    """Whether ``storage`` fails stale trials by itself (Optuna's heartbeat); ``storage`` may be
    a study's (``study._storage``: Optuna's cache around the storage made here)."""
    from optuna.storages import RDBStorage

    backend = getattr(storage, "_backend", storage)  # optuna.storages._CachedStorage keeps it there
    return isinstance(backend, RDBStorage) and backend.get_heartbeat_interval() is not None


@contextmanager
def _quiet(optuna: Any) -> Iterator[None]:
    """Silence Optuna's ExperimentalWarning for the heartbeat arguments (documented above)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        yield
