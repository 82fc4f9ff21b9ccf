# The Quiz domain with a gesture-aware state (beyond the paper): every subtask also sees the user's last gesture
# as the robot recognised it, so that a policy can copy what it saw and adapt to a new user within a dialogue.
# Everything else is configs/domains/quiz.yaml's (docs/domain-format.md: extends, seen_gesture).
extends: quiz.yaml
domain: quiz_gesture_aware
description: The Quiz of Table 2, with the user's last recognised gesture in every subtask's state.
seen_gesture: {variable: UserGesture, seen_by: all}
