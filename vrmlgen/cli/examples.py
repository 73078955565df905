"""`vrmlgen examples`: list the bundled example scenarios, or copy them out to edit."""

from __future__ import annotations

from pathlib import Path

from .output import say


def add_command(commands) -> None:
    examples = commands.add_parser("examples", help="list the bundled example scenarios, or copy them out (--out) to edit",
                                   description="Every command that takes a scenario file also takes a bundled example's name "
                                               "(a file of that name in the current folder wins).")
    examples.add_argument("names", nargs="*", metavar="NAME", help="the examples to copy (default: all)")
    examples.add_argument("--out", type=Path, metavar="DIR", help="copy the examples and the meshes and environments they load into DIR (default: only list them)")
    examples.set_defaults(run=run)


def run(args) -> int:
    from ..atomic import write_files
    from ..scenario import examples

    chosen = [examples.find(n).stem for n in args.names] if args.names else examples.names()
    if args.out is None:
        width = max(map(len, chosen))
        say(args, "\n".join(f"{name:{width}}  {examples.summary(name)}" for name in chosen))
        return 0
    files = {name: data for name, data in examples.files().items() if "/" in name or Path(name).stem in chosen}
    write_files({args.out / name: data for name, data in files.items()})
    say(args, f"wrote {len(chosen)} scenarios and the files they load (meshes, environments: {sum('/' in n for n in files)}) to {args.out}")
    return 0
