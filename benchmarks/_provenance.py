"""Which command, commit and date produced a result file.

Every headline table of ``benchmarks/results/`` opens with a provenance header.
A run records its provenance at its start (:func:`provenance`) and, next to the
CSV it writes, a sidecar ``EXPERIMENT.provenance.json`` (:func:`write_sidecar`);
a ``--from-csv`` rebuild reads the sidecar back, so that the rebuilt table names
the run that produced its rows as well as the rebuild::

    record = provenance(parser.prog, argv)      # first thing in main()
    ...
    text = table_header(csv_path, record, rebuilt=args.from_csv) + table

:func:`table_header` writes the sidecar itself unless ``rebuilt``.
:mod:`benchmarks.merge_rows` keeps, per method, the provenance of the run its rows
come from (the sidecar's ``rows``).

A record is a dict: ``command`` (``python -m benchmarks.X ARGS``), ``commit``
(``git rev-parse --short HEAD``), ``uncommitted_changes`` (``git status
--porcelain -- plyds_sklearn benchmarks`` not empty, results excluded), ``date``
(UTC, ``YYYY-MM-DD``) and optionally ``notes`` (sentences shown under the header)
and ``rows`` (after a merge: one record per group of methods, with ``methods``).
"""

import json
import shlex
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# changes under these paths make a run's code differ from its commit's
CODE_PATHS = ("plyds_sklearn", "benchmarks", ":(exclude)benchmarks/results")
MARK = "> "


def _git(*args):
    try:
        result = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True,
                                text=True, check=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return result.stdout.strip()


def provenance(prog, argv=None):
    """This run's provenance: command line, commit, uncommitted changes, UTC date.

    Parameters
    ----------
    prog : str
        How the script is started, e.g. ``"python -m benchmarks.lasa"`` (the
        scripts' ``parser.prog``).
    argv : list of str, optional
        The arguments given to ``main`` (default ``sys.argv[1:]``).

    Returns
    -------
    record : dict
        ``command``, ``commit`` (``"unknown"`` outside a git checkout),
        ``uncommitted_changes`` and ``date``.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    status = _git("status", "--porcelain", "--", *CODE_PATHS)
    return {"command": " ".join([prog, shlex.join(argv)]).strip(),
            "commit": _git("rev-parse", "--short", "HEAD") or "unknown",
            "uncommitted_changes": bool(status),
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%d")}


def sidecar_path(csv_path):
    """``EXPERIMENT.provenance.json`` next to ``EXPERIMENT.csv``."""
    csv_path = Path(csv_path)
    return csv_path.with_name(csv_path.stem + ".provenance.json")


def write_sidecar(csv_path, record):
    """Store the provenance of the run that wrote ``csv_path`` next to it."""
    path = sidecar_path(csv_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2) + "\n")
    return path


def read_sidecar(csv_path):
    """The provenance stored next to ``csv_path``, or None."""
    path = sidecar_path(csv_path)
    return json.loads(path.read_text()) if path.exists() else None


def describe(record):
    """One line: ``command`` at commit ``c`` (+ uncommitted changes) on date."""
    commit = f"`{record.get('commit', 'unknown')}`"
    if record.get("uncommitted_changes"):
        commit += " + uncommitted changes"
    return f"`{record['command']}` at commit {commit} on {record.get('date', '?')}"


def _origin(record):
    """Paragraphs saying where the rows of a CSV come from."""
    if record.get("rows"):
        parts = [f"Rows merged by {describe(record)}:\n"
                 + "\n".join(f"- {', '.join(part['methods'])}: {describe(part)}"
                             for part in record["rows"])]
    else:
        parts = [f"Rows produced by {describe(record)}."]
    return parts + list(record.get("notes", ()))


def _quote(paragraphs):
    # a Markdown block quote, one paragraph after another, then a blank line
    lines = "\n\n".join(paragraphs).splitlines()
    return "\n".join((MARK + line).rstrip() for line in lines) + "\n\n"


def header(record, csv_path=None, rebuilt=False):
    """The provenance header of a result file (a Markdown block quote).

    Parameters
    ----------
    record : dict
        This run's :func:`provenance`.
    csv_path : path, optional
        The CSV the table is built from; with ``rebuilt`` its sidecar says
        which run produced the rows.
    rebuilt : bool
        The table was rebuilt from ``csv_path`` (``--from-csv``), not run.

    Returns
    -------
    text : str
        Lines starting with ``"> "``, then a blank line.
    """
    if not rebuilt:
        return _quote([f"Produced by {describe(record)} (UTC)."]
                      + list(record.get("notes", ())))
    name = Path(csv_path).name if csv_path is not None else "its CSV"
    origin = read_sidecar(csv_path) if csv_path is not None else None
    return _quote([f"Rebuilt from `{name}` by {describe(record)} (UTC)."]
                  + (_origin(origin) if origin else [
                      "The provenance of its rows is not recorded (no "
                      f"`{sidecar_path(name).name}`)."]))


def table_header(csv_path, record, rebuilt=False):
    """:func:`header` for a table built from ``csv_path``; a run (not ``rebuilt``)
    also stores ``record`` in the CSV's sidecar."""
    if not rebuilt:
        write_sidecar(csv_path, record)
    return header(record, csv_path, rebuilt)


def strip_header(text):
    """``text`` without a provenance header at its top."""
    lines = text.splitlines(keepends=True)
    starts = (f"{MARK}Produced by", f"{MARK}Rebuilt from")
    if not lines or not lines[0].startswith(starts):
        return text
    k = 0
    while k < len(lines) and lines[k].startswith(MARK.rstrip()):
        k += 1
    while k < len(lines) and not lines[k].strip():
        k += 1
    return "".join(lines[k:])


def merged(record, committed, new, committed_methods, new_methods):
    """The sidecar of a CSV whose ``new_methods``' rows were replaced by a new run's.

    Parameters
    ----------
    record : dict
        The merge's own :func:`provenance`.
    committed, new : dict or None
        The sidecars of the committed CSV and of the new run's CSV.
    committed_methods, new_methods : list of str
        The methods of their rows.

    Returns
    -------
    record : dict
        ``record`` with ``rows``: per group of methods of the merged CSV, the
        provenance of the run its rows come from.
    """
    unknown = {"command": "(not recorded)", "commit": "unknown", "date": "?"}

    def parts_of(sidecar, methods):
        sidecar = sidecar or unknown
        return sidecar.get("rows") or [dict(sidecar, methods=list(methods))]

    parts = []
    for part in parts_of(committed, committed_methods):
        kept = [m for m in part["methods"] if m not in new_methods]
        if kept:
            parts.append(dict(part, methods=kept))
    parts += [part for part in parts_of(new, new_methods)
              if set(part["methods"]) & set(new_methods)]
    parts = [{k: v for k, v in part.items() if k not in ("rows", "notes")}
             for part in parts]
    return dict(record, rows=parts)
