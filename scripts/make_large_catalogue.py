"""Write the large-catalogue benchmark model: a preset's 1-year files concatenated ten at a time.

Output file ``k`` (of ``--files``, default 200) holds input files ``(k + j) mod N`` for
``j = 0 .. --per-file - 1`` (default 10) of the ``N`` files of ``--preset`` (default
``catalogs/heavy-short-sn``), one after the other, so every input file is used equally often.
With the shipped heavy-short-sn preset this is the large model of the performance notes
(docs/performance.md, "Large catalogues"); the forecast on it is::

    python scripts/make_large_catalogue.py --out /tmp/large-catalogue
    memforecast forecast --catalog /tmp/large-catalogue --universes 1000 --years 4

With ``--events N`` each output file holds exactly ``N`` events instead: the input files one after
the other, cycled from file ``k`` until ``N`` rows (so events repeat when ``N`` exceeds the
preset's).  The one-file catalogue year of issue 34 (2 million events, 1 year, 20 universes)::

    python scripts/make_large_catalogue.py --out /tmp/year-2m --files 1 --events 2000000
    memforecast forecast --catalog /tmp/year-2m --universes 20 --years 1

Each output file's Parquet metadata records this command and its inputs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from memforecast.population.catalogs.parquet import CATALOGUE_META_KEY


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", type=Path, default=Path(__file__).resolve().parents[1] / "catalogs" / "heavy-short-sn")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--files", type=int, default=200)
    parser.add_argument("--per-file", type=int, default=10)
    parser.add_argument("--events", type=int, default=None,
                        help="events per output file (the inputs cycled until this many rows; replaces --per-file)")
    args = parser.parse_args(argv)
    inputs = sorted(p for p in args.preset.iterdir() if p.suffix == ".parquet")
    if not inputs:
        sys.exit(f"no .parquet files in {args.preset}: give --preset a directory of 1-year Parquet files")
    tables = [pq.read_table(p) for p in inputs]
    args.out.mkdir(parents=True, exist_ok=True)
    total = 0
    for k in range(args.files):
        if args.events is None:
            used = [(k + j) % len(inputs) for j in range(args.per_file)]
        else:
            used, rows = [], 0
            while rows < args.events:
                used.append((k + len(used)) % len(inputs))
                rows += tables[used[-1]].num_rows
        table = pa.concat_tables([tables[i].replace_schema_metadata(None) for i in used])
        if args.events is not None:
            table = table.slice(0, args.events).combine_chunks()
        record = {"command": "python scripts/make_large_catalogue.py " + " ".join(argv or sys.argv[1:]),
                  "source": str(args.preset), "inputs": [inputs[i].name for i in used]}
        table = table.replace_schema_metadata({CATALOGUE_META_KEY: json.dumps(record)})
        pq.write_table(table, args.out / f"year_{k:03d}.parquet")
        total += table.num_rows
    print(f"{args.files} files, {total} events in {args.out}")


if __name__ == "__main__":
    main()
