"""How fast can the offline runner be? Its speed next to the floor its bag I/O sets, one run.

    python -m uav_prop_model.bench.offline_speed [BAG] [-r /mavros/battery:=/battery ...]

1. :func:`~..bags.offline.run_offline` on BAG (default ``bags/docile``; no report) into a
   temporary bag: wall time and x real time, as ``uav_prop offline`` prints them.
2. The I/O floor of the same job: read and deserialize every input message of BAG, then
   serialize and write as many messages as step 1 wrote (inputs copied + outputs), with the
   same rclpy serialisation and MCAP writer, and no processing at all.

Printed: both wall times, both x-real-time figures and their ratio. No offline run that keeps
writing every input and output message through rclpy's CDR can be faster than step 2 (on
this 2-core machine about x350-410 for bags/docile; issue 10 asks for x1000).
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

from ..bags.command_line import add_remap_argument, parse_remaps
from ..bags.io import BagReader, BagWriter, deserialize, serialize
from ..bags.offline import run_offline


def io_floor_s(bag: str | Path, messages_out: int, out_dir: Path) -> tuple[float, int]:
    """Seconds to read+deserialize every message of ``bag`` and serialize+write
    ``messages_out`` messages (the inputs cycled); returns (seconds, messages read)."""
    t0 = time.perf_counter()
    msgs = []
    with BagReader(bag) as r:
        for m in r.messages():
            msgs.append((m.topic, m.msgtype, m.log_time_ns, deserialize(m.data, m.msgtype)))
    if not msgs:
        raise SystemExit(f"{bag}: no messages")
    w = BagWriter(out_dir / "floor")
    topics: set[str] = set()
    for k in range(messages_out):
        topic, msgtype, t_ns, msg = msgs[k % len(msgs)]
        name = f"{topic}/copy{k // len(msgs)}"
        if name not in topics:
            w.add_topic(name, msgtype)
            topics.add(name)
        w.write(name, t_ns, serialize(msg))
    w.close()
    return time.perf_counter() - t0, len(msgs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.offline_speed",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("bag", nargs="?", default="bags/docile")
    add_remap_argument(ap, help="rename a bag topic, FROM:=TO (default "
                       "/mavros/battery:=/battery); one per -r, repeatable")
    a = ap.parse_args(argv)
    a.remap = a.remap or ["/mavros/battery:=/battery"]
    with tempfile.TemporaryDirectory(prefix="uav_prop_speed_") as tmp:
        res = run_offline(a.bag, Path(tmp) / "offline", remaps=parse_remaps(a.remap))
        written = res.input_messages + res.output_messages
        shutil.rmtree(Path(tmp) / "offline")
        floor_s, n_in = io_floor_s(a.bag, written, Path(tmp))
    dur = res.bag_duration_s
    print(f"offline run : {res.wall_s:6.2f} s for {dur:.0f} s of flight = x{dur / res.wall_s:.0f} "
          f"real time ({res.input_messages} in, {written} written)")
    print(f"I/O floor   : {floor_s:6.2f} s (read+deserialize {n_in}, serialize+write {written}) "
          f"= x{dur / floor_s:.0f} real time at most")
    print(f"ratio       : the offline run takes {res.wall_s / floor_s:.1f}x its I/O floor")
    return 0


if __name__ == "__main__":
    sys.exit(main())
