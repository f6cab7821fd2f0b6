# boxbot: a robot given as its own MJCF (robots/boxbot.xml, written in the style users write theirs),
# read by the importer (docs/mjcf_import.md): `twir robot robots/boxbot.yaml` prints its parameters.
name: boxbot
description: "a hand-written MJCF robot: box chassis with battery and head, cylinder wheels, faces +y"
mjcf: boxbot.xml              # relative to this file's folder
left_wheel: wheel_left_joint  # the hinge joints; the chassis is the one free body (unnamed)
right_wheel: wheel_right_joint
