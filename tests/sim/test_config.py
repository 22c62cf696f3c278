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

    base = SimConfig().replace(**KEY_NEUTRAL_DEFAULTS)  # the simulator before the fields
    for name, neutral in KEY_NEUTRAL_DEFAULTS.items():
        assert name not in base.key()
        other = (not neutral) if isinstance(neutral, bool) else 2.5
        changed = base.replace(**{name: other})
        assert changed.key()[name] == other
        assert changed.key() != base.key()


def test_the_glitch_rules_are_on_by_default_and_change_the_keys():
    """glitch_throw_speed and glitch_spread are on in both presets (0 of 250 `random`
    divergences, docs/simulator.md), so those keys differ from the old physics' ones."""
    from harness.sim.config import KEY_NEUTRAL_DEFAULTS

    for name in ("default", "tiny"):
        cfg = get_preset(name)
        assert cfg.glitch_throw_speed == 48.0 and cfg.glitch_spread is True
        old = cfg.replace(glitch_throw_speed=0.0, glitch_spread=False)
        assert "glitch_spread" in cfg.key() and "glitch_spread" not in old.key()
        assert old.key() == {k: v for k, v in cfg.key().items()
                             if k not in KEY_NEUTRAL_DEFAULTS}


def test_preset_keys_are_pinned(monkeypatch):
    """Every cache (initial states, references, demonstrations) and every run.json holds
    these keys: a change here re-makes every user's caches and refuses their resumes, so it must
    be deliberate (docs/simulator.md, "Cache keys of later fields"). The keys changed once,
    on purpose, when glitch_throw_speed and glitch_spread went on (the old physics had
    2e750abf09b598ef and c9aac0923d1ec41c; checked below). They are the keys of the first
    simulator revision; a later revision changes them all
    (tests/harness/test_cache_keys.py)."""
    import harness.sim.config as sim_config
    from harness.sim.config import get_preset
    from harness.util.jsonvalues import parameters_digest

    monkeypatch.setattr(sim_config, "SIM_BEHAVIOUR_REVISION", sim_config.FIRST_SIM_REVISION)

    old_physics = {"glitch_throw_speed": 0.0, "glitch_spread": False}
    before = {"default": "2e750abf09b598ef", "tiny": "c9aac0923d1ec41c"}
    assert {name: parameters_digest(get_preset(name).replace(**old_physics).key())[:16]
            for name in before} == before
    pinned = {"default": "8e885a4fd131386d", "tiny": "d140a992f7cfd087"}
    assert {name: parameters_digest(get_preset(name).key())[:16] for name in pinned} == pinned


def test_field_overrides_parse_numbers_and_booleans_and_refuse_the_rest():
    from harness.sim.config import parse_field_override

    assert parse_field_override("glitch_throw_speed=24") == ("glitch_throw_speed", 24.0)
    assert parse_field_override("max_step_repairs=10") == ("max_step_repairs", 10)
    assert parse_field_override("glitch_spread=false") == ("glitch_spread", False)
    assert parse_field_override("pick_place_style=arc") == ("pick_place_style", "arc")
    for bad in ("glitch_spred=1", "glitch_spread=maybe", "timestep=fast", "timestep"):
        with pytest.raises(ValueError, match="--set") as info:
            parse_field_override(bad)
        assert "\n" not in str(info.value)
