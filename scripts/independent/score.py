#!/usr/bin/env python3
"""Diagnoses every case of an independent-recordings folder with `platform diagnose` and compares
what it accepted with the truth in cases.json. Plain Python (no Basilisk needed).

    score.py OUT_DIR [--platform target/debug/platform] [--model assets/independent_reference.toml]
             [--cases null,inertia_error] [--json summary.json]
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out_dir")
    ap.add_argument("--platform", default=str(REPO / "target" / "debug" / "platform"))
    ap.add_argument("--model", default=str(REPO / "assets" / "independent_reference.toml"))
    ap.add_argument("--cases", help="comma-separated case names (default: every case in cases.json)")
    ap.add_argument("--json", help="write the summary here")
    a = ap.parse_args()
    out = Path(a.out_dir)
    doc = json.loads((out / "cases.json").read_text())
    wanted = set(a.cases.split(",")) if a.cases else None
    rows = []
    for c in doc["cases"]:
        if wanted and c["case"] not in wanted:
            continue
        res = out / f"{c['name']}-diagnosis.json"
        cmd = [a.platform, "diagnose", str(out / c["train"]), "--holdout", *[str(out / h) for h in c["holdout"]],
               "--model", a.model, "--json", str(res), "--quiet"]
        t0 = time.time()
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            print(f"{c['name']}: diagnose failed: {p.stderr.strip()}", file=sys.stderr)
            rows.append({"name": c["name"], "error": p.stderr.strip()})
            continue
        d = json.loads(res.read_text())
        accepted = [{"effect": e["effect"], "parameters": e["parameters"], "interval": e.get("interval", {})}
                    for e in d["accepted"]]
        names = [e["effect"] for e in accepted]
        withheld = c["withheld"]
        hit = names[: len(withheld)] == withheld or (set(names) == set(withheld))
        covered = []
        for e in accepted:
            truth = c["truth"].get(e["effect"], {})
            for k, v in truth.items():
                lo, hi = e["interval"].get(k, [None, None])
                covered.append(lo is not None and lo <= v <= hi)
        row = {
            "name": c["name"],
            "withheld": withheld,
            "accepted": accepted,
            "named_right": hit,
            "truth_in_interval": f"{sum(covered)}/{len(covered)}" if covered else "",
            "holdout_cost": d["holdout_cost"],
            "seconds": round(time.time() - t0, 1),
        }
        rows.append(row)
        print(f"{c['name']:<22} withheld {','.join(withheld) or '-':<38} accepted {','.join(names) or '-':<38} "
              f"{'ok ' if hit else 'MISS'} truth in 95 %: {row['truth_in_interval'] or '-':<5} "
              f"held-out cost {' -> '.join(f'{x:.4f}' for x in d['holdout_cost'])}  ({row['seconds']} s)", flush=True)
        for e in accepted:
            truth = c["truth"].get(e["effect"], {})
            for k, v in e["parameters"].items():
                lo, hi = e["interval"].get(k, [float("nan")] * 2)
                t = truth.get(k)
                print(f"    {e['effect']}.{k} = {v:.4g}  (95 %: {lo:.4g} .. {hi:.4g})" + (f"  truth {t:.4g}" if t is not None else ""))
    n = [r for r in rows if "error" not in r]
    print(f"{sum(r['named_right'] for r in n)}/{len(n)} cases named right")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
