"""interseg: the incremental dialog system (dialog paper §IV–V-A, Fig. 2 and Fig. 4).

- :mod:`dialog.concepts` — typed concepts with inheritance (Red ⊂ Color ⊂ Concept).
- :mod:`dialog.grammar` — the domain grammar: phrases → concepts, shared by the interpreter,
  the vocalizer and the JSGF grammar of the speech recogniser; its parts are
  :mod:`dialog.patterns` (the pattern syntax and :class:`~dialog.patterns.Phrase`),
  :mod:`dialog.phrases` (the domain phrases) and :mod:`dialog.tokens` (tokenizing).
- :mod:`dialog.interpreter` — best phrase sequence in the words; fillers, repairs;
  :mod:`dialog.wordlists` — the words it skips, drops or reads as changing a meaning;
  :mod:`dialog.spelling` — typing and recognition slips; :mod:`dialog.answer_parts` — what
  an answer's phrases say, part by part; :mod:`dialog.told_counts` — counts told from the
  robot's ("one missing", "one of them is two objects"); :mod:`dialog.assessments` — what
  "looks good", "it looks fine" judge.
- :mod:`dialog.contextualizer` — ellipsis, anaphora, yes/no, barge-in awareness.
- :mod:`dialog.action_manager` — dialog state, referring expressions, disambiguation.
- :mod:`dialog.vocalizer` — robot acts → words.
- :mod:`dialog.recognizer`, :mod:`dialog.speech_config`, :mod:`dialog.speech` — typed words,
  pocketsphinx and its settings, espeak-ng; :mod:`dialog.fsg` — the speech grammar's
  search graph determinised and minimised;
  :mod:`dialog.adapt` — per-speaker adaptation of the acoustic model (sphinxtrain);
  :mod:`dialog.recorded` — recorded audio in place of a microphone and a loudspeaker.
- :mod:`dialog.iu`, :mod:`dialog.modules`, :mod:`dialog.payloads` — incremental units
  (ADD/REVOKE/COMMIT, grounded_in) and the modules; :mod:`dialog.session` wires them.
- :mod:`dialog.runner` — the only place with threads: input, streaming output with
  barge-in, the threaded module runner, the conversation loop.
- :mod:`dialog.console` — the person's terminal, shared by the robot's lines and the
  tree's progress lines.
- :mod:`dialog.refs` — object concepts ↔ the dialog acts' ``ObjectRef`` (the names that tell
  segments of one colour apart are made in :mod:`perception.attributes`).
- :mod:`dialog.service` — ``dialog/ask`` on the bus.
- :mod:`dialog.simulated_speaker` — the simulated person's wordings (``oracle-speech``).

The modules are imported by their own names; the package exports them, nothing else.
"""

__all__ = [
    "action_manager",
    "adapt",
    "answer_parts",
    "assessments",
    "concepts",
    "console",
    "contextualizer",
    "fsg",
    "grammar",
    "interpreter",
    "iu",
    "modules",
    "patterns",
    "payloads",
    "phrases",
    "recognizer",
    "recorded",
    "refs",
    "runner",
    "service",
    "session",
    "simulated_speaker",
    "speech",
    "speech_config",
    "spelling",
    "tokens",
    "told_counts",
    "vocalizer",
    "wordlists",
]
