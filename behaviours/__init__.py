"""interseg: behaviours package — the application: the py_trees tree that runs the loop, the
configuration, the wiring of the nodes, the run's record and report, and the command line.

- :mod:`behaviours.trees` — the tree: look → segment → rank → ask or push → re-segment →
  verify → again, built from :mod:`behaviours.tree_parts` (py_trees' parts to run it, plain
  ones to draw it); :mod:`behaviours.leaves` — its generic service-call leaf;
  :mod:`behaviours.steps` — what each leaf does (the one place knowing the services'
  messages); :mod:`behaviours.blackboard` — every blackboard key; :mod:`behaviours.services`
  — helpers about the services' replies.
- :mod:`behaviours.config` — the configuration file, one section per node (``docs/config.md``);
  :mod:`behaviours.config_ranges` — the range of each of its numbers;
  :mod:`behaviours.lazy_fields` — section defaults built when first read.
- :mod:`behaviours.wiring` — the one place that picks sim or real drivers and starts the
  services; :mod:`behaviours.tree_run` — one run of the tree: ticked to its end, recorded,
  reported; :mod:`behaviours.run_watch` — nodes that leave, arms left mid-push;
  :mod:`behaviours.signals` — SIGTERM as Ctrl-C.
- :mod:`behaviours.recorder`, :mod:`behaviours.report`, :mod:`behaviours.images` — the run
  file, its HTML report and pictures; :mod:`behaviours.run_metrics` — what a run scored;
  :mod:`behaviours.plotting` — the plots (matplotlib);
  :mod:`behaviours.segment_links` — segments followed across steps;
  :mod:`behaviours.tree_drawing` — the tree as text and graph; :mod:`behaviours.feedback_words`
  — py_trees' decorators' feedback in words; :mod:`behaviours.viewer` — the
  live viewer.
- :mod:`behaviours.cli` — the ``interseg`` command; :mod:`behaviours.commands` — its
  sub-commands.

The modules are imported by their own names; the package exports them, nothing else.
"""

__all__ = [
    "blackboard",
    "cli",
    "commands",
    "config",
    "config_ranges",
    "feedback_words",
    "images",
    "lazy_fields",
    "leaves",
    "plotting",
    "recorder",
    "report",
    "run_metrics",
    "run_watch",
    "segment_links",
    "services",
    "signals",
    "steps",
    "tree_drawing",
    "tree_parts",
    "tree_run",
    "trees",
    "viewer",
    "wiring",
]
