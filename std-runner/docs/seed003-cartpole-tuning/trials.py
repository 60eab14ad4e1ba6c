#!/usr/bin/env python3
"""Every trial of the studies in an Optuna storage (the first argument, e.g. sqlite:///study.db) as CSV on
stdout: study, trial, state, value, the per-seed mean greedy returns, the wall seconds, then the parameters
(a column per name, empty where a study has no such parameter). Needs Optuna."""

import csv
import json
import sys

import optuna


def main():
    storage = sys.argv[1]
    rows, names = [], set()
    for summary in sorted(optuna.get_all_study_summaries(storage), key=lambda s: s.study_name):
        study = optuna.load_study(study_name=summary.study_name, storage=storage)
        for t in study.get_trials(deepcopy=False):
            names.update(t.params)
            seconds = (t.datetime_complete - t.datetime_start).total_seconds() if t.datetime_complete else ""
            rows.append({"study": summary.study_name, "trial": t.number, "state": t.state.name,
                         "value": "" if t.value is None else repr(t.value),
                         "seed_means": json.dumps(t.user_attrs.get("seed_means", [])),
                         "seconds": seconds if seconds == "" else f"{seconds:.1f}", **t.params})
    out = csv.DictWriter(sys.stdout, ["study", "trial", "state", "value", "seed_means", "seconds"] + sorted(names))
    out.writeheader()
    out.writerows(rows)


if __name__ == "__main__":
    sys.exit(main())
