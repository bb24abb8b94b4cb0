"""
A case file on a Dask cluster
=============================

A study written as a case file and run as restartable batches on a Dask cluster (here a
local one with one worker; give the scheduler's address of a real cluster instead). Running
it again in the same directory finishes an interrupted sweep and repeats nothing.
"""

import tempfile
from pathlib import Path

from dask.distributed import Client, LocalCluster

import wingstore as ws

work = Path(tempfile.mkdtemp())
case = work / "case.toml"
case.write_text(ws.WingStore.preset("paper").to_case())  # the paper's configuration, every key
wing = ws.WingStore.from_case(case).replace(
    sweep={"store_spans": [0.68], "gap_ratios": [0.0, 0.5], "speed_ratios": [0.9, 1.2],
           "initial_conditions": [1], "duration": 2.0, "batch_size": 2})

if __name__ == "__main__":
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
                           dashboard_address=None)
    with cluster, Client(cluster):
        table = wing.sweep(work / "runs", scheduler=cluster.scheduler_address)
    print(table)
    table.plot()
