"""Ship a chain's Table II as one results file the notebooks read without running it:
``autophoto/weights/table2-w<W>.gz`` (gzipped results JSON, every method, the per-episode
records without their trajectories) and its card ``table2-w<W>.json``.

    python tools/ship_table2.py --world 2 RESULTS.json [RESULTS.json ...] --command "autophoto evaluate ..." ...

The results are merged with ``merge_results`` (they must come from the same starts, scorer and
environment); each ``--command`` is one that made a part, in order.
"""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", nargs="+", help="evaluate --json files of one protocol")
    ap.add_argument("--world", type=int, required=True)
    ap.add_argument("--command", action="append", required=True, help="the command that made a part (repeatable)")
    ap.add_argument("--notes", default="")
    a = ap.parse_args(argv)

    from autophoto._io import sha256_file, write_card
    from autophoto.evaluation import protocol as P
    from autophoto.versions import versions

    if len(a.command) != len(a.results):
        raise SystemExit(f"give one --command per results file ({len(a.results)} files, {len(a.command)} commands)")
    merged = None
    for path in a.results:
        part = P.load_results(path)
        merged = part if merged is None else P.merge_results(merged, part)
    if dict(merged["config"].get("env_kwargs") or {}).get("world", 1) != a.world:
        raise SystemExit(f"the results are of world {merged['config'].get('env_kwargs')}, not --world {a.world}")
    for recs in merged["episodes"].values():
        for r in recs:
            r.pop("trajectory", None)  # the paths are the bulk of the file; the records keep start and final poses
    dest = P.shipped_table2_path(a.world)
    P.save_results(merged, dest)
    metrics = {m: {f: {k: s[k] for k in ("n", "success_rate", "success_se", "median_steps", "forced_capture_rate")}
                   for f, s in v["families"].items()} for m, v in merged["methods"].items()}
    card = {"artifact": dest.name,
            "what": f"Table II of world {a.world}'s shipped chain: every method from the same seeded starts, "
                    "gzipped results JSON (autophoto.evaluation.protocol.load_results reads it; "
                    "load_shipped_table2 checks it against this card first); episode records without trajectories",
            "command": " && ".join(a.command),
            "config": {k: v for k, v in merged["config"].items() if k != "methods"},
            "seed": merged["config"]["seed"],
            "data": {"parts": [{"path": str(p), "sha256": sha256_file(p)} for p in a.results]},
            "metrics": {"table2": metrics, "markdown": P.table2_markdown(merged)},
            "versions": versions(), "notes": a.notes}
    write_card(dest, card)
    print(P.table2_markdown(merged))
    print(f"{dest} ({dest.stat().st_size / 1e6:.2f} MB) and its card {dest.with_suffix('.json').name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
