"""Run every benchmark and write the figures: `python -m bench --out bench/results.json`.

Each module `bench/<area>.py` defines functions named `bench_*` (or one `run`) that return a dict
of figures (throughput, seconds, counts), or None when it is not asked for this time (the 5 mm
matrix): its figures already in `--out` are kept, as are the other modules' with `--only AREA`.
Each benchmark's figures carry the date they were taken.
"""

import argparse
import importlib
import json
import os
import pkgutil
import platform
import sys
import time
import traceback
from pathlib import Path


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m bench")
    parser.add_argument("--out", default="bench/results.json")
    parser.add_argument("--only", action="append", default=[], help="run only these modules")
    args = parser.parse_args(argv)

    here = Path(__file__).parent
    results = {"machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                           "cpus": os.cpu_count(), "date": time.strftime("%Y-%m-%d %H:%M:%S")},
               "benchmarks": {}}
    failed, skipped = 0, set()
    for info in sorted(pkgutil.iter_modules([str(here)]), key=lambda m: m.name):
        if info.name.startswith("_") or (args.only and info.name not in args.only):
            continue
        module = importlib.import_module(f"bench.{info.name}")
        names = sorted(n for n in dir(module) if n.startswith("bench_"))
        for name in names or (["run"] if hasattr(module, "run") else []):
            key = f"{info.name}.{name.removeprefix('bench_')}"
            print(f"[bench] {key} ...", flush=True)
            t0 = time.perf_counter()
            try:
                figures = getattr(module, name)()
            except Exception:  # one broken benchmark must not hide the others
                failed += 1
                figures = {"error": traceback.format_exc(limit=3)}
            if figures is None:
                print(f"[bench] {key}: not asked for, its last figures are kept", flush=True)
                skipped.add(key)
                continue
            figures = dict(figures)
            figures["bench_wall_s"] = round(time.perf_counter() - t0, 3)
            figures["date"] = time.strftime("%Y-%m-%d %H:%M:%S")
            results["benchmarks"][key] = figures
            print(json.dumps({key: figures}, indent=1, default=str), flush=True)

    out = Path(args.out)
    if out.exists():   # the benchmarks not run keep their last figures
        kept = json.loads(out.read_text()).get("benchmarks", {})
        results["benchmarks"] = {k: v for k, v in kept.items() if k in skipped or (
            args.only and k.split(".")[0] not in args.only)} | results["benchmarks"]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(out.suffix + ".tmp")
    tmp.write_text(json.dumps(results, indent=2, default=str) + "\n")
    os.replace(tmp, out)
    print(f"[bench] wrote {out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
