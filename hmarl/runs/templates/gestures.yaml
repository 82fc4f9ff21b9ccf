# The hand-coded non-verbal baseline of ${name} (section 4 of the paper): one gesture for every verbal
# action. Written by `hmarl init` as a placeholder: the first gesture the constraints allow with each act.
# Replace each with the gesture people find natural with it; the simulated users' shared convention
# (`users.intuitive_gestures` of the simulator file) is this file too.
gestures:
${gestures}