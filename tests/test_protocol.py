"""One set of protocol constants (bpcsp.synth.protocol): every user reads the same values."""

import inspect

from bpcsp.synth import protocol


def test_every_user_takes_the_protocol_from_one_module():
    import bpcsp.evaluate as ev
    import bpcsp.evaluate._bench as bench
    import bpcsp.synth as synth

    assert synth.SCENARIOS is protocol.THESIS_SCENARIOS
    assert synth.FAMILIES is protocol.FAMILIES and synth.ALL_SCENARIOS is protocol.ALL_SCENARIOS
    assert ev.THESIS_SCENARIOS is protocol.THESIS_SCENARIOS
    assert ev.THESIS_ANGLES_DEG is protocol.THESIS_ANGLES_DEG
    assert ev.THESIS_DISTANCES_M is protocol.THESIS_DISTANCES_M
    assert ev.THESIS_REPEATS == protocol.THESIS_REPEATS
    assert ev.SCENARIO_ORDER is protocol.ALL_SCENARIOS
    assert (bench._SCENARIOS, bench._ANGLES, bench._DISTANCES) == (
        protocol.THESIS_SCENARIOS, protocol.THESIS_ANGLES_DEG, protocol.THESIS_DISTANCES_M)


def test_write_dataset_defaults_are_the_protocol():
    # write_dataset (bpcsp/synth/_dataset.py) still spells its defaults out; this keeps them equal
    from bpcsp.synth import write_dataset

    p = inspect.signature(write_dataset).parameters
    assert tuple(p["scenarios"].default) == protocol.THESIS_SCENARIOS
    assert tuple(p["angles"].default) == protocol.THESIS_ANGLES_DEG
    assert tuple(p["distances"].default) == protocol.THESIS_DISTANCES_M
    assert p["per_position"].default == protocol.THESIS_REPEATS


def test_protocol_is_the_thesis_grid():
    # thesis 5.3-5.4: five scenarios x three angles x four distances x ten repeats = 600 images
    n = (len(protocol.THESIS_SCENARIOS) * len(protocol.THESIS_ANGLES_DEG)
         * len(protocol.THESIS_DISTANCES_M) * protocol.THESIS_REPEATS)
    assert n == 600
    assert protocol.ALL_SCENARIOS[:5] == protocol.THESIS_SCENARIOS
    assert not set(protocol.FAMILIES) & set(protocol.THESIS_SCENARIOS)
