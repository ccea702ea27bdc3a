"""``uav-tracker eval``: C3Net against the detector + tracker baselines, the paper's Tables 2, 3 and 4.

* :mod:`.config` -- :class:`EvalSettings` (one run) and :class:`SceneRef` (a sequence by name);
* :mod:`.methods` -- every compared method built by name in any worker process;
* :mod:`.windows` -- the labelled still windows ``uav-tracker evaluate`` draws (Table 2's);
* :mod:`.still` -- Table 2 jobs; :mod:`.closed_loop` -- Table 3 jobs (real replays + per-frame
  traces); :mod:`.computing` -- Table 4 (one fresh process per method);
* :mod:`.runner` -- jobs in parallel processes with a progress bar; :mod:`.report` and
  :mod:`.figures` -- ``report.md``, ``report.json`` and the PNGs;
* :mod:`.detection_metrics` -- detection recall / precision, the evidence behind the tuned settings
  (``benchmarks/tune_detectors.py``).
"""
