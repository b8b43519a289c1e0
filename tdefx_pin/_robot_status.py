# ruff: noqa: E501
"""Which names of tdefx-sim --list run: written by scripts/check_robots.py (do not edit).

Rerun ``python scripts/check_robots.py`` after upgrading example-robot-data.
"""

#: The example-robot-data version the names were checked with.
CHECKED_VERSION = "5.0.0"

#: name -> (status, flags, note): status is runs, needs (these flags, because of the
#: note) or fails (the note says why).
# fmt: off
STATUS: dict[str, tuple[str, str, str]] = {
    "alex_nub_hands": ("runs", "", ""),
    "alex_psyonic_hands": ("needs", "--lock Left_index_q2,Left_middle_q2,Left_ring_q2,Left_pinky_q2,Right_index_q2,Right_middle_q2,Right_ring_q2,Right_pinky_q2", "mimic joints whose leader the URDF lacks"),
    "alex_sake_hands": ("runs", "", ""),
    "allegro_left_hand": ("fails", "", "loads, but the default run is refused: the plant's damping/stiffness (fastest mode 1.943e+06 1/s on the sampled poses, h_rk\u00b7|\u03bc| = 194 at dt/substeps = 0.0001 s) is beyond RK4's stability (|R| > 1; 2.785 for a damper): the passive terms would pump energy into the arm; use --substeps 677 ([simulation] substeps = 677) or --dt 1.47710487445e-07"),
    "allegro_right_hand": ("fails", "", "loads, but the default run is refused: the plant's damping/stiffness (fastest mode 1.943e+06 1/s on the sampled poses, h_rk\u00b7|\u03bc| = 194 at dt/substeps = 0.0001 s) is beyond RK4's stability (|R| > 1; 2.785 for a damper): the passive terms would pump energy into the arm; use --substeps 677 ([simulation] substeps = 677) or --dt 1.47710487445e-07"),
    "asr_twodof": ("runs", "", ""),
    "baxter": ("runs", "", ""),
    "bravo7_gripper": ("needs", "--lock bravo_finger1_joint,bravo_finger2_joint", "bravo_finger1_joint, bravo_finger2_joint move(s) no mass: singular mass matrix"),
    "bravo7_no_ee": ("runs", "", ""),
    "double_pendulum": ("runs", "", ""),
    "double_pendulum_continuous": ("runs", "", ""),
    "double_pendulum_simple": ("runs", "", ""),
    "finger_edu": ("runs", "", ""),
    "kinova": ("runs", "", ""),
    "panda": ("runs", "", ""),
    "panda_collision": ("runs", "", ""),
    "planar_3link": ("runs", "", ""),
    "planar_5link": ("runs", "", ""),
    "planar_7link": ("runs", "", ""),
    "so100": ("runs", "", ""),
    "so101": ("runs", "", ""),
    "talos_arm": ("runs", "", ""),
    "tiago": ("needs", "--substeps 2", "damped joints RK4 resolves only at 2 substeps (else the run is untrusted)"),
    "tiago_dual": ("runs", "", ""),
    "tiago_no_hand": ("fails", "", "loads, but the default run is refused: the plant's damping/stiffness (fastest mode 2.517e+05 1/s on the sampled poses, h_rk\u00b7|\u03bc| = 25.2 at dt/substeps = 0.0001 s) is beyond RK4's stability (|R| > 1; 2.785 for a damper): the passive terms would pump energy into the arm; use --substeps 88 ([simulation] substeps = 88) or --dt 1.13636363636e-06"),
    "tiago_pro": ("runs", "", ""),
    "two_link": ("runs", "", ""),
    "ur10": ("runs", "", ""),
    "ur10_limited": ("runs", "", ""),
    "ur3": ("runs", "", ""),
    "ur3_gripper": ("runs", "", ""),
    "ur3_limited": ("runs", "", ""),
    "ur5": ("runs", "", ""),
    "ur5_gripper": ("runs", "", ""),
    "ur5_limited": ("runs", "", ""),
    "xarm7": ("needs", "--substeps 5", "damped joints RK4 resolves only at 5 substeps (else the run is untrusted)"),
    "z1": ("needs", "--substeps 2", "damped joints RK4 resolves only at 2 substeps (else the run is untrusted)"),
}

#: name -> (kind, degrees of freedom) of the model that runs: kind is arm (one serial
#: chain from a fixed base) or tree (its joints branch: hands, two arms, a mobile base).
KIND: dict[str, tuple[str, int]] = {
    "alex_nub_hands": ("tree", 19),
    "alex_psyonic_hands": ("tree", 31),
    "alex_sake_hands": ("tree", 23),
    "allegro_left_hand": ("tree", 16),
    "allegro_right_hand": ("tree", 16),
    "asr_twodof": ("arm", 2),
    "baxter": ("tree", 17),
    "bravo7_gripper": ("arm", 6),
    "bravo7_no_ee": ("arm", 6),
    "double_pendulum": ("arm", 2),
    "double_pendulum_continuous": ("arm", 2),
    "double_pendulum_simple": ("arm", 2),
    "finger_edu": ("arm", 3),
    "kinova": ("arm", 6),
    "panda": ("arm", 7),
    "panda_collision": ("arm", 7),
    "planar_3link": ("arm", 3),
    "planar_5link": ("arm", 5),
    "planar_7link": ("arm", 7),
    "so100": ("arm", 6),
    "so101": ("arm", 6),
    "talos_arm": ("arm", 7),
    "tiago": ("tree", 48),
    "tiago_dual": ("tree", 101),
    "tiago_no_hand": ("tree", 12),
    "tiago_pro": ("tree", 23),
    "two_link": ("arm", 2),
    "ur10": ("arm", 6),
    "ur10_limited": ("arm", 6),
    "ur3": ("arm", 6),
    "ur3_gripper": ("arm", 6),
    "ur3_limited": ("arm", 6),
    "ur5": ("arm", 6),
    "ur5_gripper": ("arm", 6),
    "ur5_limited": ("arm", 6),
    "xarm7": ("arm", 7),
    "z1": ("arm", 7),
}
# fmt: on
