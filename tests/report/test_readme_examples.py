"""The README example report: summary lines parsed, spread over seeds, a failed run shown and not averaged."""

from dy3dgs.report.readme_examples import render

LINE = ("synth_walking | fused+single_pass (flow=dis, depth=map) | ATE RMSE {ate} cm (sim3) | tracking {fps} FPS | "
        "end-to-end 20.0 FPS | peak memory 400 MB | frames 150 (lost 0) | ok")


def test_spread_over_seeds_and_a_failed_run_is_listed_not_averaged():
    lines = [(0, LINE.format(ate="2.00", fps="40.0")), (1, LINE.format(ate="4.00", fps="30.0")),
             (2, "(failed: exit 2: ['error: ...'])")]
    text = render([("The main job", "python bench.py", lines)])
    assert "ATE RMSE (cm, all frames): 3.00 (min 2.00, max 4.00, 2 runs)" in text
    assert "tracking FPS: 35.00 (min 30.00, max 40.00, 2 runs)" in text
    assert "seed 2: (failed" in text
