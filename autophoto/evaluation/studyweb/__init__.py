"""The preference study with real people: a local web page (paper Sec. 7.4).

``autophoto study serve --results T2.json --db study.sqlite`` renders each pair's photographs once
(the evaluation's start and final poses), stores them beside
the database and serves the study on 127.0.0.1; ``autophoto study analyze --db study.sqlite``
computes the simulated study's statistics from the judgements; ``autophoto study simulate`` sends
the simulated study's panel participants through the same HTTP endpoints.

* :mod:`.store`: the SQLite database (WAL, mode 0600; one committed row per judgement), making a
  study and refusing to re-make one with other inputs, participants' plans (opaque item ids and
  photograph links), answers and their checks, completion codes;
* :mod:`.app`: the FastAPI app (consent page, study page, JSON API, photographs), its body limit
  and its Host / Origin check;
* :mod:`.server`: uvicorn on a socket bound first, in the foreground, in a thread, or as a child
  process that dies with its parent;
* :mod:`.simulation`: simulated participants over HTTP; :mod:`.analysis`: the statistics, CSV.
"""

from __future__ import annotations

from ..._lazy import exports

__getattr__, __dir__, __all__ = exports(__name__, globals(), {
    "prepare_study": ".store", "Study": ".store", "StudyError": ".store", "images_dir": ".store",
    "make_app": ".app", "InProcessServer": ".server", "spawn_server": ".server",
    "simulate": ".simulation", "simulated_web_study": ".simulation", "analyze": ".analysis",
    "format_analysis": ".analysis", "judgements_csv": ".analysis",
})
