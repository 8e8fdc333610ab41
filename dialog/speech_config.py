"""The speech recogniser's settings (:class:`SpeechConfig`), apart from the recogniser so
that the ``--config`` file and the command line read them without loading pocketsphinx."""

from __future__ import annotations

from dataclasses import dataclass

from dialog.grammar import SPEECH_EXCLUDED

__all__ = ["SpeechConfig"]


@dataclass(frozen=True)
class SpeechConfig:
    """pocketsphinx settings and the audio front end.

    Attributes:
        beam: main pruning beam (smaller is faster, less accurate).
        wbeam: word-exit beam (1e-34: chosen on the development voices with the minimal
            grammar graphs, :attr:`minimise_grammar`; 7e-29 before them).
        pbeam: phone-transition beam.
        wip: word insertion penalty (lower: fewer spurious short words at the ends).
        lw: language weight, the grammar's log probabilities scaled by it against the
            acoustic scores (6.5: pocketsphinx's default).
        chunk_samples: samples fed per step when decoding a buffer.
        noise_floor_rms: RMS (int16 units) of a seeded Gaussian noise floor added to the
            audio. Synthesised speech has stretches of exact digital zeros, which the
            decoder's noise estimation and cepstral normalisation handle badly; a real
            microphone's floor is higher than this. 0 turns it off.
        exclude: words and alternatives left out of the speech grammar
            (:data:`dialog.grammar.SPEECH_EXCLUDED`).
        espeak_pronunciations: add the espeak-ng pronunciations of the domain words
            (:data:`dialog.recognizer.PRONUNCIATIONS_FILE`) to the standard dictionary ones.
        state_grammars: decode against the answers expected after the robot's last act
            (:meth:`SpeechRecognizer.expect`), falling back to the whole grammar when that
            finds nothing.
        cmn_redecode: when the live cepstral mean moved by more than this (Euclidean,
            cepstral units) during an utterance — the first utterance of a session, or a
            new room or microphone — decode the utterance again with the updated mean.
            The live mean starts from the model's prior, far from a real voice, and a first
            answer decoded with it is often wrong. 0 turns it off.
        endpointing: feed the decoder only the speech and ``endpoint_margin_s`` of quiet
            on each side of it. A long stretch of quiet (or of the noise floor) after the
            last word makes the decoder add a phone or a word there ("one" heard as
            "white", "ones"). Off, every sample is fed.
        endpoint_rms: a 10 ms frame of input quieter than this RMS (int16 units, before
            the noise floor) counts as quiet.
        endpoint_margin_s: quiet kept after the last loud frame (and before the first one
            when ``endpoint_lead_s`` is below 0).
        endpoint_lead_s: quiet kept before the first loud frame (below 0: ``endpoint_margin_s``).
            Quiet or noise fed before the words can be heard as a sound ("yes" as
            "these"); 0.03 s because with the trailing noise trimmed (``endpoint_tail_snr``)
            the 0.1 s margin before the words cost sentences on noisy input and none on clean.
        endpoint_snr: a frame is also quiet when its RMS is below this many times the
            input's noise level (the ``endpoint_noise_quantile`` of the frame RMS over the
            last ``endpoint_noise_window_s`` of earlier input, across utterances: a
            microphone's floor stays; none before 0.2 s of input), so noise louder than
            ``endpoint_rms`` is trimmed too instead of being decoded as fricatives ("fine",
            "split") around the words. 0: off, the default (the weak onsets it trims cost
            more words than the noise it removes).
        endpoint_tail_snr: once the words have started, a frame ends the part fed only when
            its RMS is at least this many times the noise level (as for ``endpoint_snr``):
            noise after the last word waits, and only ``endpoint_margin_s`` of it is fed at
            the end; the onsets stay judged by ``endpoint_rms``. 0: off; 3 because the noise
            after the answer was decoded as words ("fine", "one") and 6 trimmed word ends.
        endpoint_noise_quantile: which quantile of the recent frame RMS is the noise level.
        endpoint_noise_window_s: how much recent input the noise level is taken over.
        unexpected_weight: a state grammar holds the unexpected answers too, each weighted
            by this against 1 for an expected one (JSGF weights), so an answer the robot
            did not expect is heard as itself rather than forced into an expected one.
            0 leaves them out (only the fallback to the whole grammar when nothing was
            heard).
        choose_full: with state grammars, decode every utterance against the whole grammar
            too and keep that result when its path score beats the state grammar's by more
            than ``choose_margin``: an answer the robot did not expect is heard as itself.
            Both searches start from the same cepstral mean, so their scores (log
            likelihood, acoustic and grammar) are comparable.
        choose_margin: how much better (pocketsphinx log units) the whole grammar's path
            score must be. The whole grammar spreads its probability over more answers, so
            an expected answer scores a little lower in it than in the state grammar.
        choose_parallel: a second decoder with the whole grammar is fed alongside (its
            result is ready when the person stops); off, the buffered utterance is decoded
            again in :meth:`SpeechRecognizer.finish`.
        choose_beam: the main and phone beams of the chooser's second decoder (0: ``beam``
            and ``pbeam``). Pruning changes which paths survive, not their scores, so a
            narrower beam keeps the scores comparable and makes the larger search cheaper.
        choose_gate: below 0, the chooser decodes against the whole grammar only when the
            state grammar's path score per frame is below this (an answer forced into the
            expected ones fits them badly), by decoding the buffered utterance again (no
            second decoder); 0: every utterance.
        fsgusefiller: let the grammar search insert silence and fillers between words.
        bestpath: pocketsphinx's best-path search over the word lattice at the end of every
            utterance (off: the grammar search's own best path; the lattice is then built
            only when the N-best list is read, :attr:`complete_nbest`).
        fillers: the filler words of the acoustic model's noise dictionary the search may
            insert (``fsgusefiller``), e.g. ``("<sil>", "[NOISE]")``; empty: all of them.
        topn: Gaussians per mixture scored in full (fewer: faster, coarser).
        ds: frame downsampling (2 scores every other frame: about half the search time).
        batch_cmn: when the cepstral mean jumped (``cmn_redecode``), decode the utterance
            again with the cepstra normalised by their mean over the utterance (batch CMN),
            and start the live mean from that mean. The live mean moves only about a third
            of the way to a new voice's mean in one utterance, so the ordinary second pass
            still decodes a new speaker's first answer with a mean far from theirs.
        vtln: speaker normalisation by vocal tract length: the front end's mel filters
            are warped (``inverse_linear``: the filter at warped frequency f reads the
            spectrum at ``warp`` × f) by a factor estimated per speaker. After each of the
            first ``warp_utterances`` utterances of a speaker, the words heard are aligned
            to the audio with every factor of ``warp_grid`` (each from the same cepstral
            mean, one alignment pass to settle the mean for that factor and one to score);
            the factor whose summed path score (log likelihood) is best is kept, and the
            utterance is decoded again when it changed. A new speaker is a jump of the
            cepstral mean (``cmn_redecode``): the scores start again.
        warp: the warp factor before any estimate (1: no warping).
        warp_grid: the factors tried by the estimate.
        warp_utterances: how many utterances of a speaker the estimate sums over.
        mllr: unsupervised speaker adaptation (:mod:`dialog.adapt`): the audio and the
            words heard in the first ``mllr_utterances`` confident utterances of a speaker
            (path score per frame at least ``mllr_min_score``) give one global MLLR
            transform of the acoustic model's means (sphinxtrain's ``bw`` and
            ``mllr_solve``, in a child process started when the last of them is heard),
            and the later utterances of that speaker are decoded with it. A new speaker is
            a jump of the cepstral mean (``cmn_redecode``): back to the speaker-independent
            model, and a new estimate. Needs the Debian packages of
            :data:`dialog.adapt.DEBIAN_PACKAGES`; without them it is off (logged).
        mllr_utterances: utterances of a speaker the transform is estimated from.
        mllr_min_score: an utterance whose path score per frame is below this is not used.
        mllr_mult: estimate the full matrix and the shift (off: only the shift).
        mllr_weight: the transform is moved towards the identity by this (1: as estimated;
            :func:`dialog.adapt.shrink_mllr`).
        mllr_max_utterances: after the first estimate, the transform is estimated again
            from all of the speaker's confident utterances so far every
            ``mllr_utterances`` more, up to this many (``mllr_utterances``: only once).
        mllr_wait: the next utterance waits for a running estimate (off: it is decoded
            without the transform when the estimate has not finished yet).
        complete_nbest: when the best path ends inside a phrase (its words are no whole
            sentence of the grammar searched: the search ran out of audio, or a noise
            took the last word), the first of this many N-best entries that is a whole
            sentence replaces it (the N-best list repeats a sentence in several word
            timings, so a few dozen entries hold only a few sentences). 0 turns it off.
        minimise_grammar: search each grammar's minimal deterministic graph
            (:func:`dialog.fsg.minimal_fsg`: the same sentences and best costs) instead of
            pocketsphinx's conversion of the JSGF grammar, whose null transitions and
            per-rule states multiply the words and filler loops the search enters (on: the
            real-time factor falls about threefold, clean and noisy). A speaker's MLLR
            transform (:attr:`mllr`) is decoded with the JSGF graphs, as its settings were
            chosen.
        silprob: probability of the silence the grammar search may insert between words
            and at the ends (pocketsphinx's ``-silprob``: 0.005). 0.1 because with the
            minimal graphs the quiet after a short answer was heard as a word ("yes" as
            "yes it").
        fsg_push: with ``minimise_grammar``, move each sentence's grammar cost towards its
            first words (:func:`dialog.fsg.minimal_fsg`); off, the costs stay where the
            determinisation put them.
        prefix_weight: grammar weight of a yes / no said before a content phrase against
            1 for either alone (:meth:`dialog.grammar.Grammar.to_jsgf`); 0: unweighted.
    """

    beam: float = 1e-48
    wbeam: float = 1e-34
    pbeam: float = 1e-48
    wip: float = 0.1
    lw: float = 6.5
    chunk_samples: int = 1600
    noise_floor_rms: float = 50.0
    exclude: tuple[str, ...] = SPEECH_EXCLUDED
    espeak_pronunciations: bool = True
    state_grammars: bool = True
    cmn_redecode: float = 7.0
    endpointing: bool = True
    endpoint_rms: float = 100.0
    endpoint_margin_s: float = 0.1
    endpoint_lead_s: float = 0.03
    endpoint_snr: float = 0.0
    endpoint_tail_snr: float = 3.0
    endpoint_noise_quantile: float = 0.1
    endpoint_noise_window_s: float = 3.0
    unexpected_weight: float = 0.0
    choose_full: bool = False
    choose_margin: float = 400.0
    choose_parallel: bool = True
    choose_beam: float = 0.0
    choose_gate: float = 0.0
    fsgusefiller: bool = True
    bestpath: bool = True
    fillers: tuple[str, ...] = ()
    topn: int = 4
    ds: int = 1
    batch_cmn: bool = False
    vtln: bool = False
    warp: float = 1.0
    warp_grid: tuple[float, ...] = (0.88, 0.92, 0.96, 1.0, 1.04, 1.08, 1.12)
    warp_utterances: int = 3
    mllr: bool = False
    mllr_utterances: int = 3
    mllr_min_score: float = -40.0
    mllr_mult: bool = True
    mllr_weight: float = 1.0
    mllr_max_utterances: int = 3
    mllr_wait: bool = True
    complete_nbest: int = 50
    prefix_weight: float = 0.0
    minimise_grammar: bool = True
    fsg_push: bool = True
    silprob: float = 0.1

    @classmethod
    def enrolled(cls) -> SpeechConfig:
        """For a person who reads the enrolment prompts first (``interseg ask --enrol``).

        MLLR on, and the whole grammar decoded again when the state grammar's path score
        per frame is below -32, without fillers. ``bench/bench_dialog.py --speech-only
        --mllr-enrol --choose-full --no-filler --choose-gate -32`` (2026-12-14): sentence
        accuracy tuning 96.2 %, held-out 96.9 %, new held-out 84.0 %, unexpected 75.0 %
        (enrolment alone: 96.2 / 96.9 / 77.0 / 39.3 %), median CPU RTF 0.030-0.059.
        """
        return cls(mllr=True, choose_full=True, choose_gate=-32.0, fsgusefiller=False)
