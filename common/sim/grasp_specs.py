"""What the Fig. 6 / Fig. 10 trials grasp and how: one :class:`GraspSpec` per object.

Plain data (no MuJoCo): the in-process trials (``common.sim.grasp_trials``) and the
simulated operator's task scripts (``common.sim.operator_tasks``) both read it. Importing
the task scripts loads no trial runner; building a pinch from above still does (its grasp
geometry, ``human_grasp_frame`` and ``top_grasp_rotation``, lives in ``grasp_trials``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

__all__ = ["GRASP_SPECS", "GraspSpec"]


@dataclass(frozen=True)
class GraspSpec:
    """How one object is grasped in a trial.

    Attributes:
        name: spec name (``<object>`` or ``<object>_<variant>``).
        obj: scene object (``common.models.scene.ALL_OBJECTS``).
        grasp: "precision" or "power" (the Fig. 6 grasp type).
        human_pose: "pinch_index", "tripod" or "power" (the operator's grasp).
        approach: "top" (palm down, fingers along the object's heading) or "side" (thumb up,
            palm facing the object from the robot's side).
        grasp_height_m: height above the table of the point the hand closes on [m].
        width_m: object size across the grasp at robot scale [m] (power: diameter).
        standoff_m: extra distance between palm and object the operator leaves [m].
        hand_yaw_rad: heading of the hand's x axis relative to the object's heading (top).
        hand_pitch_rad: fingers tipped down from the horizontal (top), so the forearm comes
            from above rather than along the table.
        yaw_matters: False for round objects (their heading is not varied).
        squeeze_m: how far the operator's power grasp closes past skin contact [m] (wrap
            diameter, human scale; ``power_contact_diameter_m``).
        symmetry_rad: headings this far apart grasp the object alike (pi: the closing line
            has no sign; pi/2: a square block).
        grasp_offset_m: where the hand closes, in the object's horizontal frame [m] (its
            balance point when the origin is not: the flashlight's head is heavy).
        yaw0_rad: nominal heading of the object on the table [rad].
        diagonal_approach: side grasps: come in diagonally, from a pre-grasp also
            ``TrialConfig.pregrasp_back_m`` toward the wrist (False: straight along the palm
            normal).
        xy_m: nominal table position [m] (None: ``TrialConfig.nominal_xy_m``); top grasps sit
            further out, where the arm reaches down over the object comfortably.
    """

    name: str
    obj: str
    grasp: str
    human_pose: str
    approach: str
    grasp_height_m: float
    width_m: float
    standoff_m: float = 0.0
    hand_yaw_rad: float = 0.0
    hand_pitch_rad: float = 0.6
    yaw_matters: bool = True
    squeeze_m: float = 0.01
    xy_m: tuple[float, float] | None = None
    symmetry_rad: float = math.pi
    grasp_offset_m: tuple[float, float] = (0.0, 0.0)
    yaw0_rad: float = 0.0
    diagonal_approach: bool = True


_TOP_XY_M = (0.68, 0.0)
# The flashlight lies with its body's axis 24 mm above the table at the balance point (origin
# 23 mm up, tilted 2 deg by the wider head); body radius 20 mm.
_FLASHLIGHT_AXIS_M = 0.024
# It is pinched 6 mm (0.3 radius) below that axis, as people pinch a pen lying on a table: a
# pinch chord under the axis squeezes the body up into the fingers, one above it squeezes it
# out downwards. At the axis, the hybrid fingertips (the thumb placed by eq 1's thumb ->
# finger vectors relative to the robot's other fingers, not by its wrist -> tip vector) closed
# on a chord above it: in the 4 of seeds 0-6 that dropped the body, thumb and index both
# touched it 5-8 mm above its axis (force-weighted, at the start of the hold; direct
# Cartesian -5 to +3 mm, hybrid's 3 holds -1 to +4 mm), and it crept out after 2.9-4.7 s.
# Seeds 0-41, at the axis / 6 mm below: hybrid 24/42 / 40/42, direct Cartesian 42/42 / 39/42
# (0.017-0.019 m alike; lower, the opposed thumb of the arriving hand lands on the 26 mm head
# when the drawn placement error is low: the 3 direct Cartesian misses).
_FLASHLIGHT_PINCH_BELOW_AXIS_M = 0.006
GRASP_SPECS: dict[str, GraspSpec] = {
    s.name: s
    for s in (
        # Precision grasps: fingertips on a small object, from above.
        GraspSpec("red_block", "red_block", "precision", "pinch_index", "top", 0.03, 0.06,
                  xy_m=_TOP_XY_M, symmetry_rad=math.pi / 2),
        GraspSpec("flashlight", "flashlight", "precision", "pinch_index", "top",
                  _FLASHLIGHT_AXIS_M - _FLASHLIGHT_PINCH_BELOW_AXIS_M, 0.04,
                  hand_yaw_rad=math.pi / 2, xy_m=_TOP_XY_M, grasp_offset_m=(0.027, 0.0)),
        GraspSpec("green_block", "green_block", "precision", "tripod", "top", 0.03, 0.06,
                  xy_m=_TOP_XY_M, symmetry_rad=math.pi / 2),
        # Power grasps: fingers and palm around a cylinder-like body, from the side.
        GraspSpec("bottle", "bottle", "power", "power", "side", 0.09, 0.07, standoff_m=0.006,
                  yaw_matters=False),
        GraspSpec("cleanser_bottle", "cleanser_bottle", "power", "power", "side", 0.1, 0.056,
                  standoff_m=0.006, yaw0_rad=math.pi / 2),  # broad face toward the palm
        GraspSpec("wine_glass", "wine_glass", "power", "power", "side", 0.13, 0.084,
                  standoff_m=0.006, yaw_matters=False),
        # The other rigid objects of Fig. 10, for the services loop's simulated operator
        # (common.sim.operator_tasks); the Fig. 6 trials do not run them.
        # The phone flat on the table: across its width, the fingertips 9 mm above the table
        # (the phone is 12 mm thick) and tipped down 0.3 rad, so that they meet its edges
        # before the table. The tripod did not lift it, nor the pinch at 0.6 rad (whose index
        # stopped on the table); along its length, the reach timed out.
        GraspSpec("phone", "phone", "precision", "pinch_index", "top", 0.009, 0.076,
                  hand_yaw_rad=math.pi / 2, hand_pitch_rad=0.3, xy_m=_TOP_XY_M),
        # The cleanser bottle by the top of its narrow faces, from above: wrapped from the
        # side without an opposed thumb, the loop operator's fingers pushed it off the palm.
        GraspSpec("cleanser_bottle_top", "cleanser_bottle", "precision", "pinch_index", "top",
                  0.19, 0.056, hand_yaw_rad=math.pi / 2, xy_m=_TOP_XY_M),
        # The hammer lying on the table: by its head, across the head's thickness, closing
        # along the handle, beside it (3.5 cm off the axis): the centre of mass (8.4 cm from
        # the handle's middle toward the head) is then 3.5 cm from the pinch line. Across the
        # handle at the balance point, the thumb landed on the head, 3.4 cm away.
        GraspSpec("hammer", "hammer", "precision", "pinch_index", "top", 0.02, 0.044,
                  xy_m=_TOP_XY_M, grasp_offset_m=(0.14, 0.035)),
        # The glasses lying open: across one lens, along the frame, the fingers tipped down
        # 0.3 rad. Not lifted through the loop: 4 mm above the table the fingertips have
        # nothing to close on (at 0.6 and 0.9 rad a digit felt the table at once).
        GraspSpec("glasses", "glasses", "precision", "pinch_index", "top", 0.004, 0.056,
                  hand_pitch_rad=0.3, xy_m=_TOP_XY_M, grasp_offset_m=(0.0, 0.034)),
        # The headphones lying flat: one ear cup across its diameter, along the cups' line,
        # which passes 2 cm from the centre of mass. Across the 1.2 cm band, the index
        # landed on the cup 5 cm away.
        GraspSpec("headphones", "headphones", "precision", "pinch_index", "top", 0.018, 0.08,
                  hand_yaw_rad=math.pi / 2, xy_m=_TOP_XY_M, grasp_offset_m=(0.0, 0.085)),
        # The binoculars lying on the table: one tube by its two end faces.
        GraspSpec("binoculars", "binoculars", "precision", "pinch_index", "top", 0.032, 0.13,
                  xy_m=_TOP_XY_M, grasp_offset_m=(0.0, 0.036)),
        # The teapot by the rim of its lid, from above, the fingers tipped down 0.3 rad: at
        # 0.6 the closing line falls 22° toward the index, which met the pot's shoulder
        # below the lid while the thumb was on the lid's top.
        GraspSpec("teapot", "teapot", "precision", "pinch_index", "top", 0.13, 0.06,
                  hand_yaw_rad=math.pi / 2, hand_pitch_rad=0.3, xy_m=_TOP_XY_M,
                  yaw_matters=False),
        # Non-rigid objects (Fig. 10), power-grasped from the side, straight in: coming in
        # diagonally, the little fingertip touched them on the way (cup, seed 1000: 1.8 N
        # felt at the first frame of the closure), so the operator with feedback did not
        # close (0/10 lifted).
        # Straight in, the thumb starts 3-15 mm inside them; soft, they give way.
        GraspSpec("cup", "cup", "nonrigid", "power", "side", 0.05, 0.08, standoff_m=0.006,
                  yaw_matters=False, diagonal_approach=False),
        GraspSpec("box", "box", "nonrigid", "power", "side", 0.047, 0.09, standoff_m=0.006,
                  diagonal_approach=False),
    )
}
# The flashlight as the loop's operator pinches it: the trials' "flashlight" with the fingers
# tipped down 0.3 rad instead. At 0.6 the thumb closed on the top of the lying body and the
# index under it: the body rolled away (or, aimed with the palm as seen, turned out of the
# fingers after 4.9 s of the 5 s hold).
GRASP_SPECS["flashlight_level"] = replace(GRASP_SPECS["flashlight"], name="flashlight_level",
                                          hand_pitch_rad=0.3)
