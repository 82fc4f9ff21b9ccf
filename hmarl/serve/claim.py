"""One server per database, enforced: `hmarl serve` claims its database before it serves anything.

The store keeps in memory what it has read and written (`hmarl.serve.store`), and an online learner is one
process's, so a second server on the same database would serve stale pages, collide on the exchanges' keys and
overwrite the learners' checkpoints. A SQLite database is claimed by an exclusive lock on the file
`DB.lock` beside it (`flock`: the kernel releases it when the process ends, however it ends), which also names
the holder's pid; another database by a lease row in its `meta` table, renewed by a thread every `RENEW`
seconds and taken over only once it has lapsed (`LEASE` seconds without renewal: the holder was killed).
"""

from __future__ import annotations

import fcntl
import os
import socket
import threading
import time
from pathlib import Path
from typing import IO, Any

from hmarl.errors import ConfigError
from hmarl.serve.store import Store, sqlite_file

LEASE = 30.0
"""Seconds a lease row holds without being renewed."""
RENEW = 10.0
"""Seconds between two renewals of the lease."""


class Claim:
    """The claim of `store`'s database by this process; `release` gives it up (the end of the process does
    too). A database another server holds is refused: `ConfigError` naming its pid."""

    def __init__(self, store: Store, *, clock: Any = time.time) -> None:
        self.store, self.clock = store, clock
        self._file: IO[str] | None = None
        self._stop = threading.Event()
        self._renewer: threading.Thread | None = None
        self.holder = f"{socket.gethostname()}:{os.getpid()}:{os.urandom(4).hex()}"
        database = sqlite_file(store.url)
        if database is not None:
            self._lock(database.with_name(database.name + ".lock"))
        else:
            self._lease()

    def _lock(self, path: Path) -> None:
        stream = open(path, "a+", encoding="utf-8")  # noqa: SIM115 (held open as long as the claim)
        try:
            fcntl.flock(stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            stream.seek(0)
            pid = stream.read().strip() or "unknown"
            stream.close()
            raise ConfigError(
                str(path), "lock", f"another hmarl serve (pid {pid}) serves this database: one server per "
                "database; stop it, or give this one another --db"
            ) from None  # fmt: skip
        stream.seek(0)
        stream.truncate()
        stream.write(f"{os.getpid()}\n")
        stream.flush()
        os.chmod(path, 0o600)
        self._file = stream

    def _lease(self) -> None:
        found = self.store.take_lease(self.holder, self.clock(), LEASE)
        if found is not None:
            raise ConfigError(
                self.store.url, "meta.lease", f"another hmarl serve (pid {found.get('pid', 'unknown')} on "
                f"{found.get('host', 'unknown')}) holds this database's lease: one server per database"
            )  # fmt: skip
        self._renewer = threading.Thread(target=self._renew, name="lease", daemon=True)
        self._renewer.start()

    def _renew(self) -> None:
        while not self._stop.wait(RENEW):
            try:
                self.store.take_lease(self.holder, self.clock(), LEASE)
            except Exception as error:  # a database that is briefly away: the next renewal tries again
                print(f"hmarl serve: the lease was not renewed ({type(error).__name__})", flush=True)

    def release(self) -> None:
        self._stop.set()
        if self._file is not None:
            fcntl.flock(self._file.fileno(), fcntl.LOCK_UN)
            self._file.close()
            self._file = None
        elif self._renewer is not None:
            self._renewer.join(timeout=5)
            self.store.drop_lease(self.holder)
            self._renewer = None
