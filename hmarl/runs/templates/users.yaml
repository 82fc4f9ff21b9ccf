# The simulated users of ${name} (docs/simulator-format.md), written by `hmarl init` with neutral
# tables: replace them with what your users do. Every key below may be left out; its default is the value
# written here.
domain: ${domain}   # the domain file, relative to this one

recognition:
  speech_error: ${speech_error}          # P(a user act is recognised as another), the paper's 20 %
  gesture_error: ${gesture_error}         # P(a gesture is recognised as another)
  good_confidence: ${good_confidence}  # Beta(alpha, beta) of a correct recognition's confidence
  bad_confidence: ${bad_confidence}   # ... and of a wrong one's

# P(user act | robot's verbal act): neutral, each act answered uniformly with one of the replies it expects;
# the `default:` row answers every act not listed (here: those that expect no reply).
verbal_responses:
  default: ${going_along}   # acts the user goes along with: ${going_along_names}
${verbal_responses}
# P(user gesture | robot's gesture), the reaction when the user does not make its own preferred gesture.
# `same` stands for the robot's gesture (the user mirrors it). Neutral: no gesture in reaction.
gesture_responses:
  default: {${none}: 1.0}   # every gesture not listed: no gesture in reaction

# Users differ: each draws a value from every range when it is created, and a preferred gesture for every
# verbal act (the intuitive one with its conformity, else its own from `preferred_gestures`).
users:
  intuitive_gestures: ${gestures}   # the convention most users share (leave out: none)
  conformity: ${conformity}   # share of a user's preferences that are the intuitive gesture
  expressiveness: ${expressiveness}   # P(the user makes its preferred gesture, not a reaction)
  names: ${names}   # the names a user may give
${initiatives}  preferred_gestures:   # per speech act of the robot (or default): a user's own preferred gesture
    default: ${uniform}   # neutral: uniform
