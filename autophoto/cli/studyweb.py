"""``autophoto study serve | simulate | analyze``: the preference study with people, in a browser."""

import dataclasses
import json
import sys
from pathlib import Path
from typing import ClassVar

from ..errors import InputError, MissingFileError
from ..evaluation.studyweb.store import MAX_PHOTO_SIZE, MAX_PHOTOS, MIN_PHOTO_SIZE
from ._base import Command, Float, Int, MaybeSeed, names


@dataclasses.dataclass(frozen=True)
class StudyInputs(Command):
    """What a study database is made from (serve and simulate): checked against a database that exists."""

    db: str
    """the study's SQLite database (made here from --results when it does not exist; its photographs go to DB-STEM.images/ beside it)"""
    results: str | None = None
    """an `autophoto evaluate --json` file (needed to make the database; an existing one must have been made from this file)"""
    methods: str | None = None
    """comma-separated methods whose episodes are shown; unset: autophoto; several: one pair set each"""
    photos: Int(1, MAX_PHOTOS, none=True) = None
    """pairs per method, chosen as `autophoto study` chooses them; unset: 64, the paper's"""
    photo_size: Int(MIN_PHOTO_SIZE, MAX_PHOTO_SIZE, none=True) = None
    """side of the photographs in pixels, rendered once; unset: 512"""
    seed: MaybeSeed = None
    """seed of the pair choice and the participants; unset: 0"""

    OUTPUTS: ClassVar[dict] = {"db": "file"}

    def checked(self):
        """``(results or None, methods or None)``, every input checked (the results file and each
        method's episodes; a --db that is not a study database; no --results for a database that
        does not exist) before any port is bound or photograph rendered."""
        from ..evaluation.protocol import canonical_method
        from ..evaluation.results import read_episodes
        from ..evaluation.studyweb.store import DEFAULTS, check_servable, read_meta

        methods = None
        if self.methods is not None:
            methods = [canonical_method(m) for m in names(self.methods)]
            if not methods or len(set(methods)) != len(methods):
                raise InputError(f"--methods {self.methods!r}: give one or more distinct method names, e.g. "
                                 "autophoto,imitation")
        res = read_episodes(self.results, list(methods or DEFAULTS["methods"])) if self.results else None
        if Path(self.db).exists():
            check_servable(self.db, read_meta(self.db))
        elif res is None:
            raise MissingFileError(f"--db {self.db}: no study database there; give --results T2.json (an `autophoto "
                                   "evaluate --json` file) to make one")
        return res, methods

    def prepare(self, checked, progress=print) -> dict:
        """The study database, made from --results when it does not exist (its photographs rendered
        once), or opened when its stored inputs match (refused otherwise, before any rendering)."""
        from ..evaluation.studyweb.store import prepare_study

        res, methods = checked
        return prepare_study(self.db, res, self.results, methods=methods, photos=self.photos, seed=self.seed,
                             photo_size=self.photo_size, progress=progress)


@dataclasses.dataclass(frozen=True)
class Serve(StudyInputs):
    """serve the study as a local web page; judgements go to a SQLite database.

    Start the server once; it prints the study's address and a "new participant" link
    (http://127.0.0.1:PORT/new). Each person reads the consent page, answers every pair and ends on a
    page with their completion code; their last answer ends their session in that browser, so the
    next person to open the study's address starts as a new participant. Before seating someone at a
    browser where the previous person did not finish, open the /new link. A person who stops half-way
    can go on later from the address of their own study page (/s/...); a browser keeps an unfinished
    session for 4 hours. `autophoto study analyze --codes` lists the completion codes. The server
    answers only requests for the address it serves and from its own pages; the database is readable
    by its owner only and the request log shows no session token.
    """

    port: Int(0, 65535) = 8765
    """TCP port (0: a free one)"""
    host: str = "127.0.0.1"
    """address to listen on (127.0.0.1: this machine only; a LAN address or 0.0.0.0 opens the study to the network, with a warning)"""
    quiet: bool = False
    """no request log"""
    parent_pid: Int(1, none=True) = None
    """stop serving when this process ends (what a launcher that owns the server passes)"""

    def run(self) -> int:
        from ..evaluation.studyweb.app import make_app
        from ..evaluation.studyweb.server import (
            bind,
            is_loopback,
            make_server,
            served_hosts,
            tie_to_parent,
            url_of,
        )

        checked = self.checked()
        sock = bind(self.host, self.port)  # a port in use fails now, before any photograph is rendered
        try:
            if not is_loopback(sock):
                print(f"autophoto: warning: --host {self.host}: the study is open to every machine that can reach "
                      "this address (anyone on the network can take it and add answers); the default 127.0.0.1 "
                      "keeps it on this machine", file=sys.stderr, flush=True)
            meta = self.prepare(checked)
            server = make_server(make_app(self.db, hosts=served_hosts(self.host)),
                                 log_level="warning" if self.quiet else "info", access_log=not self.quiet)
            if self.parent_pid is not None:
                tie_to_parent(self.parent_pid, server)
            url = url_of(sock)
            print(f"serving the study on {url} ({meta['n_pairs']} pairs + {meta['n_sentinels']} sentinels per "
                  f"participant; judgements in {Path(self.db).resolve()}); Ctrl-C to stop", flush=True)
            print(f"next participant at the same browser: open {url}new (ends the browser's session and shows the "
                  "consent page)", flush=True)
            server.run(sockets=[sock])
        finally:
            sock.close()
        return 0


@dataclasses.dataclass(frozen=True)
class Simulate(StudyInputs):
    """simulated panel participants take the study through its HTTP endpoints"""

    participants: Int(1, 10_000) = 46
    """simulated participants to add (as `autophoto study`)"""
    careless_rate: Float(0.0, 1.0) = 0.4
    """share of careless participants (as `autophoto study`)"""
    concurrency: Int(1, 64) = 4
    """participants at a time"""

    def run(self) -> int:
        from ..evaluation.studyweb.simulation import simulate

        self.prepare(self.checked())
        people = simulate(self.db, self.participants, careless_rate=self.careless_rate, concurrency=self.concurrency)
        n = sum(len(p["answers"]) for p in people)
        print(f"{len(people)} simulated participants gave {n} answers through the study's HTTP endpoints; read them "
              f"with: autophoto study analyze --db {self.db}")
        return 0


@dataclasses.dataclass(frozen=True)
class Analyze(Command):
    """the study's statistics from its database (those of `autophoto study`)"""

    db: str
    """the study's SQLite database"""
    json: str | None = None
    """write the result (statistics, participants) as JSON here"""
    csv: str | None = None
    """write every judgement as CSV here"""
    min_median_s: Float(0.0, 3600.0) = 1.0
    """drop a person whose median response time is under this (the paper's; simulated participants are exempt)"""
    include_partial: bool = False
    """count participants who have not finished"""
    codes: bool = False
    """list the completion codes of the participants who finished instead of the statistics"""
    code: str | None = None
    """the participant who finished with this completion code (case and dashes ignored)"""

    OUTPUTS: ClassVar[dict] = {"json": "file", "csv": "file"}

    def run(self) -> int:
        from ..evaluation.studyweb import analysis as A
        from ..runs import write_text

        res = A.analyze(self.db, min_median_ms=1000.0 * self.min_median_s, include_partial=self.include_partial)
        if self.code is not None:
            found = A.find_code(res, self.code)
            if found is None:
                raise InputError(f"--code {self.code}: no participant of {self.db} finished with this completion "
                                 "code (`autophoto study analyze --codes` lists them)")
            print(A.format_codes([found]))
        elif self.codes:
            print(A.format_codes(A.completion_codes(res)))
        else:
            print(A.format_analysis(res))
        if self.json:
            write_text(Path(self.json), json.dumps({k: v for k, v in res.items() if k != "judgements"}, indent=1,
                                                   default=str))
            print(f"results: {Path(self.json).resolve()}")
        if self.csv:
            write_text(Path(self.csv), A.judgements_csv(res))
            print(f"judgements: {Path(self.csv).resolve()}")
        return 0
