"""SoftGym compatibility: their environment APIs and data formats on the harness.

The only place where SoftGym's y-up frame appears (docs/architecture.md, "Conventions");
every module converts through `conversions`. See docs/softgym.md.

    conversions      frames (y-up <-> z-up), camera params, pixels (their depth[u, v]), units
    cloth_env        Deng et al.'s ClothEnv: reset(config, state), pick_and_place_single ...
    pyflex           the pyflex functions their scripts call (get_positions, step, ...)
    flex_utils       their rotate_particles, move_to_pos, get_current_covered_area
    visual           their get_pixel_coord_from_world / get_world_coord_from_pixel
    gym_env          SoftGym's ClothFold API: reset(), step(action) -> 4-tuple, normalize
    picker           the PickerPickPlace action space ([x, y, z, pick] per picker)
    gymnasium_env    gymnasium registration (optional extra `softgym`)
    cached_states    SoftGym's (configs, states) pickles as harness initial cloths
    deng_dataset     All_{n}.pkl <-> harness demo datasets
"""
