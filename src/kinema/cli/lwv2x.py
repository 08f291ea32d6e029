"""``kinema lwv2x IN.lwv OUT.x``: the CD's ConvLWV -- LISET phoneme marks to a PhonemeSequence .X.

Each phoneme mark becomes one ``Phoneme`` key: its (first) IPA code sent through the remap table,
start and end in ms; the original IPA code follows as a comment, exactly as the CD's converter
wrote ``speech1.x``. ``--ipa`` takes the CD's binary ``Phoneme.ipa`` or a JSON table
(``{"0x025b": 10, ...}``); without it the mapping is the identity (ConvLWV's default database).
``--save-ipa`` writes the table in effect (``.ipa``: binary as the CD's; ``.json``: JSON).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("lwv2x", help="convert a LISET .lwv to a PhonemeSequence .x (the book's ConvLWV)", description=__doc__)
    p.add_argument("input", type=Path, help="input .lwv (LISET linguistically enhanced WAVE)")
    p.add_argument("output", type=Path, help="output .x")
    p.add_argument("--ipa", type=Path, help="remap table: the CD's binary .ipa or JSON (default: identity)")
    p.add_argument("--clear", action="store_true", help="start from ConvLWV's cleared database (every code -> 0) instead of the identity")
    p.add_argument("--set", action="append", default=[], metavar="IPA=CODE", help="change one mapping, e.g. 0x025b=10 (repeatable)")
    p.add_argument("--name", default="PSEQ", help="name of the PhonemeSequence object (default PSEQ, as ConvLWV)")
    p.add_argument("--save-ipa", type=Path, help="also write the remap table in effect (.ipa binary or .json)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(func=run)


def _table(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from ..io.lwv import RemapTable, read_ipa

    if args.ipa is not None and args.clear:
        raise InputError("--ipa and --clear are exclusive")
    tab = read_ipa(args.ipa) if args.ipa is not None else (RemapTable.cleared() if args.clear else RemapTable.identity())
    for item in args.set:
        try:
            k, v = item.split("=")
            tab.set(int(k, 0), int(v, 0))
        except ValueError:
            raise InputError(f"bad --set {item!r}", expected="IPA=CODE, e.g. 0x025b=10") from None
    return tab


def run(args: argparse.Namespace) -> int:
    from ..io.lwv import lwv_to_sequence, read_lwv
    from ..io.phonemes import write_convlwv
    from ..outputs import atomic_output, check_writable
    from ._checks import input_file, x_output

    src = input_file(args.input)
    out = x_output(args.output, args.force)
    if args.save_ipa is not None:
        check_writable(args.save_ipa, force=args.force)
        if args.save_ipa.suffix.lower() not in (".ipa", ".json"):
            raise InputError("--save-ipa must end in .ipa or .json", path=args.save_ipa)
    if not args.name.replace("_", "a").isalnum() or args.name[0].isdigit():
        raise InputError(f"bad --name {args.name!r}", expected="an .X identifier (letters, digits, _; not starting with a digit)")
    table = _table(args)
    lwv = read_lwv(src)  # every error is raised here, before anything is written
    seq = lwv_to_sequence(lwv, table, name=args.name)
    with atomic_output(out, force=args.force) as tmp:
        write_convlwv(seq, tmp)
    if args.save_ipa is not None:
        with atomic_output(args.save_ipa, force=args.force) as tmp:
            if args.save_ipa.suffix.lower() == ".json":
                tmp.write_text(table.to_json() + "\n")
            else:
                tmp.write_bytes(table.to_bytes())
    print(f"{src} -> {out}: {len(seq)} phonemes over {seq.length_ms} ms ({len(lwv.words)} words: {lwv.transcript()[:60]!r})")
    return 0
