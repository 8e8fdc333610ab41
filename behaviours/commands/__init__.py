"""Sub-commands of ``interseg``: each module exposes ``register(subparsers)``.

A command's handler is set with ``parser.set_defaults(func=handler)``; it takes the parsed
``argparse.Namespace`` and returns an exit code. Raise :class:`bus.errors.IntersegError`
subclasses for clear, non-zero exits.

- Running: :mod:`~behaviours.commands.explore` (autonomous, on the twin),
  :mod:`~behaviours.commands.session` (a person in the loop), :mod:`~behaviours.commands.serve`
  (one node), :mod:`~behaviours.commands.viewer`, :mod:`~behaviours.commands.tree`.
- One frame: :mod:`~behaviours.commands.capture`, :mod:`~behaviours.commands.segment`,
  :mod:`~behaviours.commands.ask`; twin scenes: :mod:`~behaviours.commands.scene`.
- Measuring: :mod:`~behaviours.commands.eval` (real labelled data),
  :mod:`~behaviours.commands.eval_push` (pushing, the push paper's Fig. 6 and Table I),
  :mod:`~behaviours.commands.eval_explore` (exploration runs), :mod:`~behaviours.commands.ranker`
  (train and measure the ranker).
- :mod:`~behaviours.commands._common` — the bus options and argparse types they share.

The modules are imported by their own names (the CLI loads only the command it runs); the
package exports them, nothing else.
"""

__all__ = [
    "ask",
    "capture",
    "eval",
    "eval_explore",
    "eval_push",
    "explore",
    "ranker",
    "scene",
    "segment",
    "serve",
    "session",
    "tree",
    "viewer",
]
