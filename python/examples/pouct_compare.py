"""POUCT (pomdp-py) beside RWS / PCSS / BBUMS / BBDPS on the paper's protocol.

    python python/examples/pouct_compare.py --episodes 300 --seed 2024 --seed 7 --out results/pouct

Writes <out>/results-<seed>.json (objsearch.evaluate's dict, with the
planning times) and <out>/table.md (success rate, actions over the episodes
every method solved, POUCT's planning time per decision), and prints the table.
"""

import argparse
import json
import platform
from pathlib import Path

import numpy as np

import objsearch
from objsearch.pouct import POUCTMethod

METHODS = ["rws", "pcss", "bbums", "bbdps"]
#: The joint-success set: every method but RWS (whose SR of 0.05-0.15 would
#: leave almost no joint episodes; its joint column is left blank).
JOINT = ["pcss", "bbums", "bbdps", "pouct"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", action="append", default=None, help="default: office, apartment")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, action="append", default=None, help="repeatable; default 2024")
    ap.add_argument("--out", default="out/pouct")
    a = ap.parse_args()
    worlds = a.world or ["office", "apartment"]
    seeds = a.seed or [2024]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    # Per world and method: successes, episodes, and per-episode (seed, index) -> primitives.
    rows = {}
    times = []
    for seed in seeds:
        pouct = POUCTMethod()
        r = objsearch.evaluate(worlds, METHODS + [pouct], episodes=a.episodes, seed=seed)
        times += pouct.plan_times
        r["pouct_plan_times_s"] = pouct.plan_times
        (out / f"results-{seed}.json").write_text(json.dumps(r, separators=(",", ":")))
        for e in r["episodes"]:
            d = rows.setdefault((e["world"], e["method"]), {})
            d[(seed, e["episode"])] = e["primitives"] if e["outcome"] == "Success" else None
    names = METHODS + ["pouct"]
    lines = [
        f"{a.episodes} episodes per world and seed, seeds {', '.join(map(str, seeds))} "
        f"({a.episodes * len(seeds)} per world); joint: the episodes PCSS, BBUMS, BBDPS and POUCT all solved "
        "(RWS, at SR 0.05-0.15, is left out of it).",
        "",
        "| world | method | SR | joint episodes | actions (joint) | actions (own successes) |",
        "|---|---|---|---|---|---|",
    ]
    for w in worlds:
        wname = next(k[0] for k in rows if k[0] == w or k[0].endswith(w))
        keys = sorted(rows[(wname, "rws")])
        joint = [k for k in keys if all(rows[(wname, m)][k] is not None for m in JOINT)]
        for m in names:
            d = rows[(wname, m)]
            own = [v for v in d.values() if v is not None]
            own_mean = f"{np.mean(own):.1f}" if own else "-"
            if m in JOINT:
                ja = [d[k] for k in joint]
                se = np.std(ja, ddof=1) / np.sqrt(len(ja)) if len(ja) > 1 else 0.0
                joint_col = f"{len(joint)} | {np.mean(ja):.1f} ± {se:.1f}"
            else:
                joint_col = "- | -"
            lines.append(f"| {wname} | {m} | {len(own) / len(d):.3f} | {joint_col} | {own_mean} |")
    t = np.asarray(times) * 1000
    lines += [
        "",
        f"POUCT planning time per decision: mean {t.mean():.1f} ms, median {np.median(t):.1f} ms, "
        f"max {t.max():.1f} ms over {len(t)} decisions ({platform.processor() or platform.machine()}, "
        f"one tree at a time).",
    ]
    text = "\n".join(lines) + "\n"
    (out / "table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
