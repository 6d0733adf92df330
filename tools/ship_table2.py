"""Ship the chain's Table II as one results file the notebooks read without running it:
``autophoto/weights/table2.gz`` (gzipped results JSON, every method, the per-episode
records without their trajectories) and its card ``table2.json``.

    python tools/ship_table2.py RESULTS.json [RESULTS.json ...] --command "autophoto evaluate ..." ...

The results are merged with ``merge_results`` (they must come from the same starts, scorer and
environment); each ``--command`` is one that made a part, in order. Every record gets the
scene-wide threshold of its home (``--bank-cache``: the evaluation's banks, built where missing).

    python tools/ship_table2.py --reship --bank-cache runs/banks

ships the shipped table again with the scene-wide threshold added (for one made before the
records carried it), keeping its card's commands and parts.
"""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", nargs="*", help="evaluate --json files of one protocol")
    ap.add_argument("--command", action="append", default=[], help="the command that made a part (repeatable)")
    ap.add_argument("--notes", default=None)
    ap.add_argument("--reship", action="store_true", help="the shipped table again, with the scene-wide threshold")
    ap.add_argument("--bank-cache", default=None, help="the evaluation's view banks (default: the package's cache)")
    a = ap.parse_args(argv)

    from autophoto._io import gzip_text, sha256_file
    from autophoto.cards import read_card, ship
    from autophoto.env.photo_env import default_scorer
    from autophoto.evaluation import protocol as P
    from autophoto.paths import BANK_CACHE
    from autophoto.versions import versions

    if a.reship:
        if a.results or a.command:
            raise SystemExit("--reship takes no results files or commands: it keeps the shipped card's")
        merged = P.load_shipped_table2()
        if merged is None:
            raise SystemExit("no shipped Table II to ship again")
        old = read_card(P.shipped_table2_path())
        commands, parts = old.command.split(" && "), old.data["parts"]
        notes = (old.notes or "") if a.notes is None else a.notes
    else:
        if not a.results or len(a.command) != len(a.results):
            raise SystemExit(f"give one --command per results file ({len(a.results)} files, {len(a.command)} commands)")
        merged = None
        for path in a.results:
            part = P.load_results(path)
            merged = part if merged is None else P.merge_results(merged, part)
        commands, parts = a.command, [{"path": str(p), "sha256": sha256_file(p)} for p in a.results]
        notes = a.notes or ""
    merged = P.add_scene_wide(merged, P.scene_taus(merged, default_scorer(), a.bank_cache or BANK_CACHE))
    for recs in merged["episodes"].values():
        for r in recs:
            r.pop("trajectory", None)  # the paths are the bulk of the file; the records keep start and final poses
    dest = P.shipped_table2_path()
    metrics = {m: {f: {k: s[k] for k in ("n", "success_rate", "success_se", "median_steps", "forced_capture_rate",
                                         "mean_distance_m", "success_scene_rate", "success_scene_se")}
                   for f, s in v["families"].items()} for m, v in merged["methods"].items()}
    card = {"what": "Table II of the shipped chain: every method from the same seeded starts, "
                    "gzipped results JSON (autophoto.evaluation.protocol.load_results reads it; "
                    "load_shipped_table2 checks it against this card first); episode records without trajectories",
            "command": " && ".join(commands),
            "config": {k: v for k, v in merged["config"].items() if k != "methods"},
            "seed": merged["config"]["seed"],
            "data": {"parts": parts},
            "metrics": {"table2": metrics, "markdown": P.table2_markdown(merged),
                        "places_markdown": P.table2_places_markdown(merged)},
            "versions": versions(), "notes": notes}
    ship("table2", gzip_text(P.dumps_results(merged)), dest, card)  # the bytes P.save_results writes
    print(P.table2_markdown(merged))
    print(P.table2_places_markdown(merged))
    print(f"{dest} ({dest.stat().st_size / 1e6:.2f} MB) and its card {dest.with_suffix('.json').name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
