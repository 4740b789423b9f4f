"""Merge the rows of a partial benchmark run into a committed results CSV.

Run from the repository root::

    python -m benchmarks.lasa paper --methods PLYDS PLYDS-CV --n-jobs 2 --out new/
    python -m benchmarks.merge_rows benchmarks/results/paper.csv new/paper.csv
    python -m benchmarks.lasa paper --from-csv --out benchmarks/results

Every row of the committed file whose method appears in the new run is
replaced by the new run's rows of that method; the other methods' rows are
kept as they are (their code did not change). Columns are the union of both
files'. The committed file's provenance sidecar (``paper.provenance.json``,
:mod:`benchmarks._provenance`) then says, per method, which run its rows
come from, and the rebuilt table's header lists them.
"""

import argparse
import csv
from pathlib import Path

from ._provenance import merged, provenance, read_sidecar, write_sidecar


def merge_rows(committed, new):
    """The committed rows with the new run's methods replaced.

    Parameters
    ----------
    committed, new : list of dict
        Rows as read by :class:`csv.DictReader`, each with a ``method``.

    Returns
    -------
    rows : list of dict
        The committed rows of the methods the new run does not have, then
        the new run's rows.

    Examples
    --------
    >>> old = [{"method": "A", "x": "1"}, {"method": "B", "x": "2"}]
    >>> merge_rows(old, [{"method": "B", "x": "3"}])
    [{'method': 'A', 'x': '1'}, {'method': 'B', 'x': '3'}]
    """
    replaced = {row["method"] for row in new}
    return [row for row in committed if row["method"] not in replaced] + list(new)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.merge_rows",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("committed", type=Path)
    parser.add_argument("new", type=Path)
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    read = [list(csv.DictReader(open(path, newline=""))) for path in (args.committed,
                                                                      args.new)]
    rows = merge_rows(*read)
    fields = sorted({key for row in rows for key in row})
    with open(args.committed, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    methods = sorted({row["method"] for row in read[1]})
    write_sidecar(args.committed, merged(
        record, read_sidecar(args.committed), read_sidecar(args.new),
        list(dict.fromkeys(row["method"] for row in read[0])),
        list(dict.fromkeys(row["method"] for row in read[1]))))
    print(f"{args.committed}: {len(rows)} rows ({', '.join(methods)} from {args.new})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
