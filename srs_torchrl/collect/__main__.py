"""``python -m srs_torchrl.collect [serve|export|summary]``: collect subgoals from people.

    python -m srs_torchrl.collect --domain fourrooms --db study.sqlite         # serve (the default)
    python -m srs_torchrl.collect export --db study.sqlite --out my_subgoals.csv
    python -m srs_torchrl.collect summary --db study.sqlite --plot subgoals.png
    python -m srs_torchrl.train shaping.subgoals=my_subgoals.csv               # learn from them
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from srs_torchrl.collect.store import SubmissionStore
from srs_torchrl.collect.tasks import DOMAINS

COMMANDS = ("serve", "export", "summary")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m srs_torchrl.collect", description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.split("\n")[1:]))
    sub = p.add_subparsers(dest="command", metavar="{serve,export,summary}")

    s = sub.add_parser("serve", help="start the web app (the default command)")
    s.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1: this machine only; 0.0.0.0 opens it to the network, "
                        "with a warning)")
    s.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="a host name the server also answers to (repeatable): a reverse proxy's public name, or this "
                        "machine's DNS name; requests naming any other host are refused with 403")
    s.add_argument("--port", type=int, default=8000, help="port (default 8000; 0 picks a free one)")
    s.add_argument("--db", default="subgoals.sqlite", help="the SQLite file (created if missing)")
    s.add_argument("--domain", choices=DOMAINS, default="fourrooms", help="what participants are asked about")
    s.add_argument("--map", default=None,
                   help="four-rooms: a layout text file (a rectangular grid, 'w' or '#' = wall, space = free, the "
                        "last free cell reachable from the first; default the paper's map); pinball: simple | hard | "
                        "medium | box | empty | a map file in the pinball map format (default simple)")
    s.add_argument("--max-subgoals", type=int, default=5, help="most subgoals a participant may place (default 5)")
    s.add_argument("--min-subgoals", type=int, default=1,
                   help="fewest subgoals a submission needs (default 1; the paper asked for exactly 2)")
    s.add_argument("--radius", type=float, default=None, help="pinball subgoal radius (default: the target's)")
    s.add_argument("--instructions", default=None,
                   help="a plain-text file with the consent and instructions text (paragraphs split by blank lines)")
    s.add_argument("--max-body-bytes", type=int, default=64 * 1024, help="request size limit (default 65536)")

    e = sub.add_parser("export", help="write the submissions as a subgoal CSV file for training")
    e.add_argument("--db", default="subgoals.sqlite")
    e.add_argument("--out", required=True, help="the CSV file to write")
    e.add_argument("--domain", choices=DOMAINS, default=None, help="needed when the database holds several")
    e.add_argument("--map", default=None, help="the map name, needed when the database holds several")

    m = sub.add_parser("summary", help="list the submissions and draw their subgoals")
    m.add_argument("--db", default="subgoals.sqlite")
    m.add_argument("--domain", choices=DOMAINS, default=None)
    m.add_argument("--map", default=None, help="the map (name or file) to draw, needed when the database holds several"
                                               " or the map came from a file")
    m.add_argument("--plot", default=None, help="the picture to write (default subgoals_<domain>.png)")
    m.add_argument("--no-plot", action="store_true", help="print the table only")
    return p


def _existing_store(parser: argparse.ArgumentParser, db: str) -> SubmissionStore:
    # Reading commands never create a database: a mistyped --db is an error, not an empty file.
    if not Path(db).is_file():
        parser.error(f"--db {db!r}: no such database file")
    return SubmissionStore(db)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0] not in COMMANDS and argv[0] not in ("-h", "--help")):
        argv.insert(0, "serve")  # serve is the default command
    parser = _parser()
    a = parser.parse_args(argv)
    try:
        if a.command == "serve":
            from srs_torchrl.collect.app import create_app
            from srs_torchrl.collect.server import serve
            from srs_torchrl.collect.tasks import make_task

            instructions = Path(a.instructions).read_text() if a.instructions else None
            task = make_task(a.domain, a.map, max_subgoals=a.max_subgoals, min_subgoals=a.min_subgoals,
                             radius=a.radius, instructions=instructions)
            from srs_torchrl.collect.hosts import served_hosts
            from srs_torchrl.collect.server import public_warning

            store = SubmissionStore(a.db)
            warning = public_warning(a.host)
            if warning:
                print(warning, file=sys.stderr, flush=True)
            print(f"Collecting {task.domain} subgoals (map {task.name}) into {store.path}")
            app = create_app(task, store, max_body_bytes=a.max_body_bytes, hosts=served_hosts(a.host),
                             allowed_hosts=a.allow_host)
            serve(app, a.host, a.port, announce=lambda line: print(line, flush=True))
        elif a.command == "export":
            from srs_torchrl.collect.export import export_csv, train_command

            r = export_csv(_existing_store(parser, a.db), a.out, domain=a.domain, map=a.map)
            print(f"wrote {r.path}: {r.series} series, {r.rows} rows ({r.domain}, map {r.map})")
            if r.domain != "pickplace":
                print(f"train with: {train_command(r)}")
        else:
            from srs_torchrl.collect.export import select_group
            from srs_torchrl.collect.summary import plot_subgoals, summary_table, task_for_group

            store = _existing_store(parser, a.db)
            print(summary_table(store, a.domain))
            if not a.no_plot:
                map_file = a.map if a.map and Path(a.map).is_file() else None  # else a map's name, or none
                group = select_group(store, a.domain, Path(map_file).name if map_file else a.map)
                if group["domain"] != "pickplace":
                    task = task_for_group(group, map_file)
                    subs = [s for s in store.submissions(domain=group["domain"], map=group["map"])
                            if s["map_digest"] == group["map_digest"]]
                    from srs_torchrl.collect.export import check_out_path

                    plot = check_out_path(store.path, a.plot or f"subgoals_{group['domain']}.png", "--plot")
                    out = plot_subgoals(task, subs, plot)
                    print(f"wrote {out}")
    except (ValueError, OSError) as e:
        parser.exit(2, f"{parser.prog} {a.command}: error: {e}\n")
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
