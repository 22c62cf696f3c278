import pytest

from harness.sim.config import PRESETS, SimConfig, get_preset


def test_presets_are_frozen_sim_configs():
    assert {"default", "tiny"} <= set(PRESETS)
    for cfg in PRESETS.values():
        assert isinstance(cfg, SimConfig)
        with pytest.raises(AttributeError):
            cfg.timestep = 1.0  # type: ignore[misc]
    assert 15 <= get_preset("default").vertices_per_side <= 20
    assert get_preset("tiny").vertices_per_side < get_preset("default").vertices_per_side


def test_unknown_preset_names_the_choices():
    with pytest.raises(ValueError, match=r"'huge'.*default.*tiny") as info:
        get_preset("huge")
    assert "\n" not in str(info.value)


def test_replace_rejects_unknown_fields():
    assert get_preset("tiny").replace(timestep=0.001).timestep == 0.001
    with pytest.raises(ValueError, match="stifness"):
        get_preset("tiny").replace(stifness=3.0)


def test_later_fields_leave_the_key_only_at_their_neutral_value():
    """A field added after caches were written keeps old keys at the value that reproduces
    the old physics, and changes the key at any other value."""
    from harness.sim.config import KEY_NEUTRAL_DEFAULTS, SimConfig

    base = SimConfig()
    for name, neutral in KEY_NEUTRAL_DEFAULTS.items():
        assert getattr(base, name) == neutral
        assert name not in base.key()
        changed = base.replace(**{name: 48.0})
        assert changed.key()[name] == 48.0
        assert changed.key() != base.key()


def test_preset_keys_are_pinned():
    """Every cache (initial states, references, demonstrations) and every run.json holds
    these keys: a change here re-makes every user's caches and refuses their resumes, so it
    must be deliberate (docs/simulator.md, "Cache keys of later fields"). The values are
    the keys the presets had at commit b3949e6."""
    from harness.jsonvalues import parameters_digest
    from harness.sim.config import get_preset

    pinned = {"default": "2e750abf09b598ef", "tiny": "c9aac0923d1ec41c"}
    assert {name: parameters_digest(get_preset(name).key())[:16] for name in pinned} == pinned
