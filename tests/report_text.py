"""What the report of the run of known answers says in words that hold no number of the run:
its explanations, captions and notes, and what its files table says each file holds
(tests/test_known_report.py checks report.md against these).  A report whose layout or wording
changes on purpose changes these with it."""

EXPLANATIONS = [
    "*Test stage, mean ± sd over replications of the mean over the level's words. The paper "
    '(section 3) gives the final errors in its text and the average errors only as the bars of '
    'Fig. 4 (no numbers).*',
    '*Fig. 4 reproduced: average (left) and final (right) posture error at test per level; bars '
    "mean ± sd, dots one replication each, grey the paper's reported final values.*",
    'A composite word moves the joints of all its defining words, and a steady command cannot '
    "follow the demonstrator's trajectory on any of them, so its error grows with its joint "
    'count alone. Its defining words drive disjoint joints, so the error to expect if transfer '
    'added nothing is the quadrature sum of theirs; only the excess speaks of transfer.',
    '*Test stage, rad, mean ± sd over replications.*',
    "*Mean over the level's composite words, then ± sd over replications.*",
    "*Each composite word's test error (filled, ± sd) beside the error its defining words "
    'predict (hatched), coloured by level.*',
    '*Final (left) and average (right) RMS posture error per level at every epoch: mean over '
    'replications, the band their range (lowest to highest); dashed lines are the stage '
    'boundaries, the points at the right the test (mean ± sd).*',
    '*The same per word, one panel per level (mean over replications, band: their range).*',
    'Which unit of a module carries a code, and with which sign, is arbitrary: swapping the two '
    "units of a module or flipping a unit's sign (with its weights) gives the same network. "
    "Each replication's units are relabelled in that way to match the first replication's as "
    'closely as possible before averaging.',
    '*Mean hidden activation of every word at test; columns are the 8 hidden units grouped by '
    'module, cells give mean ± sd over replications of the aligned units.*',
    'For each composite word and module, the similarity (1 − distance / largest possible '
    "distance) between the word's hidden pattern on the module and that of the defining word "
    "that drives the module (judged from the agent's own outputs at test, as the `merge` "
    'transfer judges it).',
    '*Left: similarity to the driver per module (mean ± sd over replications; black tick: mean '
    'similarity to unrelated words; pale: a module the definition leaves at rest; hatched: a '
    'module both defining words drive). Right: the overall score over driven modules and its '
    'margin over the baseline.*',
    "After Cangelosi, Greco & Harnad (2000). The network hears only the word, so a word's "
    'exemplars in an epoch are the hidden states it evokes at every step it is the input (they '
    'differ because the weights keep learning). Within: mean distance of those states to the '
    "word's centroid; between: mean distance between word centroids.",
    '*Within-word dispersion, between-word separation and their ratio per epoch (mean over '
    'replications, band: their range).*',
    "*Start and end = the stage's first and last epoch; mean ± sd over replications.*",
    "*Replication 0: hidden states of each word's first (left) and last (right) training epoch "
    'in the plane of the first two principal components (one fit for both).*',
    '*Left: motor drive of each module per word (mean over replications). Middle and right: '
    'hidden activity and motor drive per level (mean ± sd over replications).*',
    '*From the `config` metadata of the logs.*',
    "*The lexicon (from the logs' `lexicon` metadata); a word's level is one more than the "
    'highest level among its defining words.*',
    'The full resolved configuration, as every log carries it:',
    '[sim]\nmotor = "servo"\n```',
    "*The first log's `run` metadata record, and the run folder's manifest.*",
    '*Tables are parquet (read with `polars.read_parquet`); every ± in them is a `_sd` column.*',
]
FILES = {
    'categorical.png': 'categorical-perception measures over training',
    'categorical_epochs.parquet': 'within/between distances per epoch',
    'categorical_stages.parquet': 'within/between distances per stage, start vs end',
    'curves_levels.parquet': 'RMS per epoch and level, mean and sd over replications',
    'curves_levels.png': 'RMS curves per level over all epochs',
    'curves_words.parquet': 'RMS per epoch and word, mean and sd over replications',
    'curves_words.png': 'RMS curves per word',
    'fig4.png': 'Fig. 4: errors after training',
    'fig4_levels.parquet': "Fig. 4 values per level (ours, the paper's, summary.json)",
    'hidden_at_test.parquet': 'mean hidden activation per word and unit at test',
    'hidden_at_test.png': 'heatmap of hidden activations at test',
    'hidden_states_test.parquet':
        'per replication and word at test: raw hidden h0..h7 and output o0..o7 (units not '
        'aligned)',
    'modules.png': 'module activity by level',
    'modules_levels.parquet': 'per level and module: activity, drive, share used',
    'modules_used.parquet': 'per level: modules a word uses',
    'modules_words.parquet': 'per replication, word and module: activity and drive',
    'pca.parquet': 'PCA explained variance and separation, early vs late',
    'pca.png': 'PCA early vs late',
    'pca_points.parquet': "PCA coordinates of the plotted replication's states",
    'report.html': 'this report (HTML, same content)',
    'report.md': 'this report (Markdown)',
    'scored_trials.parquet': 'every scored trial of every replication, from angles',
    'signature.png': 'grounding-transfer signature',
    'signature_modules.parquet': 'per composite word and module: driver, similarities',
    'signature_words.parquet': 'per composite word: overall signature score',
    'test_words.parquet': 'per-word errors and success rate at test',
    'transfer_excess.png':
        "composite words against the quadrature sum of their defining words' errors",
    'transfer_excess_levels.parquet':
        "per level: the same, averaged over the level's composite words",
    'transfer_excess_words.parquet':
        'per composite word: observed, predicted (quadrature sum of its defining words) and '
        'excess test errors',
}
