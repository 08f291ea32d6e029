"""``kinema lipsync AUDIO -o OUT.x``: a PhonemeSequence from speech, automatically (the modern LISET).

Without ``--text`` the phones are recognised from the audio alone (pocketsphinx phone decoding fused
with a viseme-class model, see :mod:`kinema.face.visemenet`);
with ``--text`` (or ``--text-file``) the transcript is force-aligned to the audio, which is much
more accurate. Codes are the book demo's 0..37 (0 silence, Table 11.2's phonemes alphabetically),
ready for ``kinema demo facialanim``-style playback; ``--json`` also writes Rhubarb Lip Sync mouth
cues (A-H, X) and ``--tsv`` Rhubarb's TSV. pocketsphinx ships its US-English model: nothing is
downloaded.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("lipsync", help="phoneme sequence (.x) and mouth cues from speech audio", description=__doc__)
    p.add_argument("audio", type=Path, help="speech audio (.wav, or anything FFmpeg reads)")
    p.add_argument("-o", "--output", type=Path, help="output PhonemeSequence .x")
    p.add_argument("--text", help="the transcript (aligns to it instead of recognising phones)")
    p.add_argument("--text-file", type=Path, help="read the transcript from this file")
    p.add_argument("--method", choices=("hybrid", "phones", "words"), default="hybrid",
                   help="without a transcript: phone recognition fused with the viseme-class model (default; the best on "
                        "synthesised voices), phone recognition alone, or words recognised and aligned (the best on natural recordings)")
    p.add_argument("--json", type=Path, help="also write Rhubarb-style JSON mouth cues")
    p.add_argument("--tsv", type=Path, help="also write Rhubarb-style TSV mouth cues")
    p.add_argument("--name", default="PSEQ", help="name of the PhonemeSequence object (default PSEQ)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..face.lipsync import lipsync
    from ..face.tables import RHUBARB_OF_CODE
    from ..io.phonemes import write_convlwv
    from ..io.rhubarb import from_keys
    from ..outputs import atomic_output, check_writable
    from ._checks import input_file, x_output

    outs = [p for p in (args.output, args.json, args.tsv) if p is not None]
    if not outs:
        raise InputError("nothing to write", expected="-o OUT.x and/or --json OUT.json / --tsv OUT.tsv")
    if args.output is not None:
        x_output(args.output, args.force)
    for p in outs:
        check_writable(p, force=args.force)
    if args.text is not None and args.text_file is not None:
        raise InputError("--text and --text-file are exclusive")
    text = args.text
    if args.text_file is not None:
        try:
            text = args.text_file.read_text(encoding="utf-8")
        except OSError as exc:
            raise InputError(f"cannot read the transcript: {exc.strerror or exc}", path=args.text_file) from None
    input_file(args.audio)
    t0 = time.perf_counter()
    seq, _phones = lipsync(args.audio, text, name=args.name, method=args.method)
    took = time.perf_counter() - t0
    if args.output is not None:
        with atomic_output(args.output, force=args.force) as tmp:
            write_convlwv(seq, tmp)
    cues = from_keys(seq.start, seq.end, RHUBARB_OF_CODE[seq.codes.astype(int)], sound_file=args.audio.name)
    if args.json is not None:
        with atomic_output(args.json, force=args.force) as tmp:
            tmp.write_text(cues.to_json() + "\n")
    if args.tsv is not None:
        with atomic_output(args.tsv, force=args.force) as tmp:
            tmp.write_text(cues.to_tsv())
    audio_s = seq.length_ms / 1000.0
    mode = "aligned to the transcript" if text and text.strip() else f"{args.method} recognised from the audio alone"
    print(f"{args.audio}: {len(seq)} phonemes, {len(cues)} mouth cues over {audio_s:.2f} s ({mode}; {audio_s / max(took, 1e-9):.1f}x real time)")
    for p in outs:
        print(f"  {p}")
    return 0
