#!/usr/bin/env python3
"""The Gymnasium benchmark's records (docs/results/gym/results.json, one per run).

  gym_results.py add RESULTS RUN/result.json   append (or replace) the run's record
  gym_results.py table RESULTS                 Markdown table against CleanRL's published returns,
                                               and one benchmark JSON line per task
  gym_results.py last100 RUNS                  openrlbenchmark's reduction, estimated from the runs'
                                               logs (RUNS/<task>-<seed>/log.csv): see last100()
"""
import json
import statistics
import sys
from pathlib import Path

# CleanRL ppo_continuous_action, openrlbenchmark tag pr-424: mean ± std over seeds at 1 M steps
CLEANRL = {
    "HalfCheetah-v4": (1442.6, 46.0),
    "Walker2d-v4": (2288.0, 572.0),
    "Hopper-v4": (2383.0, 272.0),
    "Humanoid-v4": (716.0, 49.0),
    "InvertedPendulum-v4": (963.0, 22.0),
}


def load(path):
    p = Path(path)
    return json.loads(p.read_text()) if p.exists() else []


def add(path, run):
    records = load(path)
    record = json.loads(Path(run).read_text())
    # the loop's time from the run's log, which a resumed run appends to: wall_s and its split
    # cover the last process only
    log = Path(run).parent / "log.csv"
    if log.exists():
        rows = log.read_text().splitlines()
        header = rows[0].split(",")
        c, l = header.index("collection_s"), header.index("learning_s")
        values = [row.split(",") for row in rows[1:] if row]
        record["train_collection_s"] = sum(float(v[c]) for v in values)
        record["train_learning_s"] = sum(float(v[l]) for v in values)
        record["train_s"] = record["train_collection_s"] + record["train_learning_s"]
    records = [r for r in records if (r["task"], r["seed"]) != (record["task"], record["seed"])]
    records.append(record)
    records.sort(key=lambda r: (r["task"], r["seed"]))
    tmp = Path(path + ".tmp")
    tmp.write_text(json.dumps(records, indent=1) + "\n")
    tmp.replace(path)


def table(path):
    records = load(path)
    tasks = sorted({r["task"] for r in records}, key=lambda t: (t not in CLEANRL, t))
    print("| task | seeds | ours: return at 1 M steps (mean ± std) | deterministic policy | "
          "CleanRL pr-424 | ours / CleanRL | training time per run (median) | collection share |")
    print("|---|---|---|---|---|---|---|---|")
    lines = []
    for task in tasks:
        rs = [r for r in records if r["task"] == task]
        ret = [r["final_return"] for r in rs]
        det = [r["deterministic_return"] for r in rs]
        wall = [r.get("train_s", r["wall_s"]) for r in rs]
        sim = statistics.mean(r.get("train_collection_s", r["collection_s"]) / w
                              for r, w in zip(rs, wall))
        mean = statistics.mean(ret)
        std = statistics.stdev(ret) if len(ret) > 1 else 0.0
        ref = CLEANRL.get(task)
        ref_text = f"{ref[0]:.1f} ± {ref[1]:.1f}" if ref else "—"
        ratio = f"{mean / ref[0]:.2f}" if ref else "—"
        print(f"| {task} | {len(rs)} | {mean:.1f} ± {std:.1f} | {statistics.mean(det):.1f} | "
              f"{ref_text} | {ratio} | {statistics.median(wall) / 60:.1f} min | {100 * sim:.0f} % |")
        if ref:
            lines.append(json.dumps({"name": f"gym/{task}/return_1M", "unit": "return",
                                     "ours": round(mean, 1), "anchor_name": "cleanrl_pr424",
                                     "anchor": ref[0], "ratio": round(mean / ref[0], 3),
                                     "seeds": len(rs)}))
    print()
    for line in lines:
        print(line)


def last100(runs):
    """openrlbenchmark's table value (rlops.py): per run, the mean of its last 100 logged episode
    returns (metric_last_n_average_window = 100); then mean and np.std (ddof 0) over the runs.

    Our logs keep, per update, the running mean of the last 10 episodes (train.return_window).
    Walking back from the last update, each update stands for min(its episodes, 10) of the last
    100. Where an update ends at least 10 episodes (Humanoid: about 15) these are disjoint
    samples of that update's episodes and the estimate is sound; where it ends fewer (the
    1000-step tasks: 2) the windows overlap and the figure is only indicative, marked "overlap".
    """
    by_task = {}
    for log in sorted(Path(runs).glob("*/log.csv")):
        task = log.parent.name.rsplit("-", 1)[0]
        rows = log.read_text().splitlines()
        header = rows[0].split(",")
        ret, eps = header.index("mean_return"), header.index("episodes")
        total, weighted, overlap = 0, 0.0, False
        for row in reversed(rows[1:]):
            v = row.split(",")
            n = int(v[eps])
            if n == 0:
                continue
            overlap |= n < 10
            take = min(n, 10, 100 - total)
            weighted += take * float(v[ret])
            total += take
            if total >= 100:
                break
        last10 = float(rows[-1].split(",")[ret])
        by_task.setdefault(task, []).append((last10, weighted / total, overlap))
    print("| task | runs | last 10 episodes (ours), mean ± std (ddof 0) | last 100 episodes "
          "(openrlbenchmark's reduction), mean ± std (ddof 0) | CleanRL pr-424 |")
    print("|---|---|---|---|---|")
    for task, rs in sorted(by_task.items(), key=lambda t: (t[0] not in CLEANRL, t[0])):
        a, b = [r[0] for r in rs], [r[1] for r in rs]
        ref = CLEANRL.get(task)
        note = " (overlap)" if any(r[2] for r in rs) else ""
        print(f"| {task} | {len(rs)} | {statistics.mean(a):.1f} ± {statistics.pstdev(a):.1f} | "
              f"{statistics.mean(b):.1f} ± {statistics.pstdev(b):.1f}{note} | "
              f"{f'{ref[0]:.1f} ± {ref[1]:.1f}' if ref else '—'} |")


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "add":
        add(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 3 and sys.argv[1] == "table":
        table(sys.argv[2])
    elif len(sys.argv) == 3 and sys.argv[1] == "last100":
        last100(sys.argv[2])
    else:
        sys.exit(__doc__)
