"""Evaluation of detectors by the thesis protocol (chapters 5.5 and 6).

Scoring (:func:`score_image`, :func:`evaluate_run`), the thesis's tables 6.1-6.7 and the
figures it did not report (:func:`tables`, :func:`to_markdown`, :func:`to_json`), the
thesis's published figures (:func:`load_thesis_results`), plots (:func:`plot_tp_rates`,
:func:`plot_errors`) and the whole experiment (:func:`run_experiment`).

Example
-------
>>> from bpcsp.evaluate import evaluate_run, tables, to_markdown   # doctest: +SKIP
>>> res = {"priming": evaluate_run("data/manifest.jsonl", "out/priming/detections.jsonl",
...                                method_name="priming")}          # doctest: +SKIP
>>> print(to_markdown(tables(res)))                                  # doctest: +SKIP
"""

from ._experiment import (THESIS_ANGLES_DEG, THESIS_DISTANCES_M, THESIS_REPEATS, THESIS_SCENARIOS,
                          ExperimentError, dataset_fingerprint, default_data_dir, run_experiment)
from ._plots import plot_errors, plot_tp_rates
from ._scoring import (ACCEPTANCE_RADIUS_M, STRICT_ROTATION_RAD, STRICT_TRANSLATION_M, ImageRecord,
                       ImageScore, Match, RunResult, evaluate_run, read_jsonl,
                       rotation_errors, score_image)
from ._tables import SCENARIO_ORDER, tables, to_json, to_markdown
from ._thesis import THESIS_METHOD_OF, THESIS_TABLE_IDS, load_thesis_results, thesis_value

__all__ = [
    # scoring
    "score_image", "evaluate_run", "rotation_errors", "ImageScore", "Match", "ImageRecord",
    "RunResult", "read_jsonl", "ACCEPTANCE_RADIUS_M", "STRICT_TRANSLATION_M",
    "STRICT_ROTATION_RAD",
    # tables
    "tables", "to_markdown", "to_json", "SCENARIO_ORDER",
    # thesis figures
    "load_thesis_results", "thesis_value", "THESIS_METHOD_OF", "THESIS_TABLE_IDS",
    # plots
    "plot_tp_rates", "plot_errors",
    # experiment
    "run_experiment", "ExperimentError", "default_data_dir", "dataset_fingerprint",
    "THESIS_SCENARIOS", "THESIS_ANGLES_DEG", "THESIS_DISTANCES_M", "THESIS_REPEATS",
]

# benchmark: ``bpcsp bench`` (stage times against the floor, pairing scaling, peers)
from ._bench import (BENCH_STAGES, BENCH_TARGETS, FLOOR_DEFINITION,  # noqa: E402
                     bench_markdown, machine_info, write_bench_json, controlled_features,
                     floor_ms, peers_markdown,
                     protocol_frames, run_bench, run_peers, run_scaling, scaling_markdown)
from ._wall_measure import measure as measure_wall  # noqa: E402
from ._wall_oracle import search_with_true_wall  # noqa: E402
from ._wall_bound import measure_bound as measure_bound_wall  # noqa: E402
from ._linemod import Line2D, Line2DParams, LinemodUnavailable, linemod_available  # noqa: E402

__all__ += [
    "run_bench", "bench_markdown", "write_bench_json", "measure_wall",
    "search_with_true_wall", "measure_bound_wall", "run_scaling",
    "scaling_markdown", "run_peers",
    "peers_markdown", "machine_info", "protocol_frames", "controlled_features",
    "floor_ms", "BENCH_STAGES", "BENCH_TARGETS", "FLOOR_DEFINITION",
    "Line2D", "Line2DParams", "LinemodUnavailable", "linemod_available",
]
