"""Ours against SB3 and SBX DQN, whole processes, ``python -m circle_agent.bench.peers
[seeds=31,32,33] [peers=sb3,sbx] [key=value ...]``.

For each seed in turn, runs ``python -m circle_agent.train seed=S train.stop_when=circling``
(the default config, its wandb logger offline, in a temporary run dir) and each peer
(``peer_sb3``, ``peer_sbx``: the same settings, see ``peer.py``) one after the other, so that
a slow spell of a shared machine falls on all of them. Each is timed from its process's
start to its first circling evaluation (ours: ``process_at_start_s`` +
``first_circling_wall_time_s`` of its ``summary.json``; the peers report their process's age
then). Other ``key=value`` overrides go to every process. Prints a table of frames and wall
seconds to circling, seconds per frame, their medians and the peers' ratios to ours, then
one JSON line. Seconds per frame are also given after the first batch, which leaves the
imports and the build out: the seconds from the first batch to the first circling over the
frames collected in them (ours: from ``process_to_first_batch_s``, after
``collector.frames_per_batch`` frames; a peer: from its first step of the envs). A peer
that is not installed is left out with a note; a run that never circles counts as missing.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable
from operator import itemgetter
from pathlib import Path

import yaml

from circle_agent.run.help import plain
from circle_agent.study.jobs import CONFIG

PEERS = ("sb3", "sbx")


def run_ours(seed: int, overrides: list[str]) -> dict | None:
    """Frames and seconds to the first circling of a default training run, and at its first
    batch (its ``collector.frames_per_batch`` read from the config the run recorded);
    ``None``: it failed or never circled."""
    with tempfile.TemporaryDirectory() as run_dir:
        command = [
            sys.executable, "-m", "circle_agent.train", f"seed={seed}",
            "train.stop_when=circling", "train.progress_bar=false",
            f"hydra.run.dir={run_dir}", *overrides,
        ]
        done = subprocess.run(command, capture_output=True, text=True)
        summary_path = Path(run_dir) / "summary.json"
        if done.returncode != 0 or not summary_path.is_file():
            print(f"ours, seed {seed}: exit {done.returncode}: {done.stderr[-300:]}",
                  file=sys.stderr)
            return None
        summary = json.loads(summary_path.read_text())
        config = yaml.safe_load((Path(run_dir) / CONFIG).read_text())
    if any(summary.get(key) is None for key in
           ("first_circling_frames", "process_at_start_s", "process_to_first_batch_s")):
        return None
    wall = summary["process_at_start_s"] + summary["first_circling_wall_time_s"]
    return {
        "frames": summary["first_circling_frames"],
        "wall_s": round(wall, 2),
        "first_frames": config["collector"]["frames_per_batch"],  # as the run composed it
        "first_wall_s": round(summary["process_to_first_batch_s"], 2),
    }


def run_peer(peer: str, seed: int, overrides: list[str]) -> dict | None:
    """What ``peer_<peer>`` printed (``None``: it failed or never circled); raises
    ``ModuleNotFoundError`` when the library is not installed (exit code 3)."""
    command = [sys.executable, "-m", f"circle_agent.bench.peer_{peer}", f"seed={seed}",
               *overrides]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode == 3:
        raise ModuleNotFoundError(done.stderr.strip())
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 or not lines:
        print(f"{peer}, seed {seed}: exit {done.returncode}: {done.stderr[-300:]}",
              file=sys.stderr)
        return None
    result = json.loads(lines[-1])
    if result["frames"] is None:
        return None
    return {key: result[key] for key in ("frames", "wall_s", "first_frames", "first_wall_s")}


def median_of(results: list[dict | None], value: Callable[[dict], float]) -> float | None:
    """The median of ``value`` over the runs that circled (``None``: none did)."""
    values = [value(r) for r in results if r is not None]
    return statistics.median(values) if values else None


def per_frame_ms(result: dict | None) -> float | None:
    return None if result is None else 1e3 * result["wall_s"] / result["frames"]


def per_frame_after_first_ms(result: dict | None) -> float | None:
    """Milliseconds per frame from the first batch to the first circling."""
    if result is None:
        return None
    seconds = result["wall_s"] - result["first_wall_s"]
    return 1e3 * seconds / (result["frames"] - result["first_frames"])


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if {"-h", "--help"} & set(args):
        print(plain(__doc__))
        return 0
    seeds, peers, overrides = [31, 32, 33], list(PEERS), []
    try:
        for arg in args:
            name, _, value = arg.partition("=")
            if name == "seeds":
                seeds = [int(s) for s in value.split(",")]
            elif name == "peers":
                peers = [p for p in value.split(",") if p]
                unknown = set(peers) - set(PEERS)
                if unknown:
                    raise ValueError(f"peers: unknown {sorted(unknown)}, known {list(PEERS)}")
            else:
                overrides.append(arg)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    columns = ["ours", *peers]
    results: dict[str, list[dict | None]] = {name: [] for name in columns}
    for seed in seeds:
        results["ours"].append(run_ours(seed, overrides))
        for peer in list(peers):
            try:
                results[peer].append(run_peer(peer, seed, overrides))
            except ModuleNotFoundError as missing:
                print(f"{peer} left out: {missing}", file=sys.stderr)
                peers.remove(peer)
                columns.remove(peer)
                del results[peer]
        print(f"seed {seed}: " + ", ".join(f"{n} {results[n][-1]}" for n in columns),
              file=sys.stderr)

    def cell(result: dict | None) -> str:
        if result is None:
            return "-"
        return f"{result['frames']:,} / {result['wall_s']:.1f} s / {per_frame_ms(result):.2f}" \
            f" / {per_frame_after_first_ms(result):.2f}"

    print("frames / wall seconds from the process's start / ms per frame / ms per frame after "
          "the first batch, to the first circling")
    print("| seed | " + " | ".join(columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for index, seed in enumerate(seeds):
        print(f"| {seed} | " + " | ".join(cell(results[n][index]) for n in columns) + " |")
    medians = {}
    for name in columns:
        medians[name] = {
            "frames": median_of(results[name], itemgetter("frames")),
            "wall_s": median_of(results[name], itemgetter("wall_s")),
            "ms_per_frame": median_of(results[name], per_frame_ms),
            "ms_per_frame_after_first": median_of(results[name], per_frame_after_first_ms),
        }
    print("| median | " + " | ".join(
        "-" if medians[n]["wall_s"] is None else
        f"{medians[n]['frames']:,.0f} / {medians[n]['wall_s']:.1f} s / "
        f"{medians[n]['ms_per_frame']:.2f} / {medians[n]['ms_per_frame_after_first']:.2f}"
        for n in columns) + " |")
    ratios = {}
    ours = medians["ours"]
    for peer in peers:
        if ours["wall_s"] and medians[peer]["wall_s"]:
            theirs = medians[peer]
            ratios[peer] = {
                "wall": round(theirs["wall_s"] / ours["wall_s"], 3),
                "per_frame": round(theirs["ms_per_frame"] / ours["ms_per_frame"], 3),
                "per_frame_after_first": round(
                    theirs["ms_per_frame_after_first"] / ours["ms_per_frame_after_first"], 3),
            }
            print(f"{peer} / ours, median wall to circling: {ratios[peer]['wall']:.2f}x; "
                  f"median seconds per frame: {ratios[peer]['per_frame']:.2f}x, after the "
                  f"first batch: {ratios[peer]['per_frame_after_first']:.2f}x")
    print(json.dumps({"seeds": seeds, "results": results, "medians": medians,
                      "ratios": ratios}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
