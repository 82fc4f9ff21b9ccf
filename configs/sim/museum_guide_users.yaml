# The visitors of the museum guide (configs/domains/museum_guide.yaml), in the simulator format of
# docs/simulator-format.md. Made for hmarl's second domain, not measured on people: the numbers say what a
# designer expects of visitors, and docs/museum-guide.md says which of them move its results.
domain: ../domains/museum_guide.yaml

recognition:              # section 3's values, as for the Quiz
  speech_error: 0.2
  gesture_error: 0.2
  good_confidence: [6, 2]
  bad_confidence: [2, 6]

# P(visitor act | robot's verbal act); acts that expect no reply are acknowledged.
verbal_responses:
  default: {ack: 1.0}
  Salutation(Greeting): {name: 0.9, ack: 0.1}
  Request(Name): {name: 0.95, ack: 0.05}
  Apology(Name): {name: 0.95, ack: 0.05}
  Confirm(Name): {yes: 0.9, no: 0.1}
  Request(Interest): {paintings: 0.5, sculptures: 0.4, ack: 0.1}
  Apology(Interest): {paintings: 0.5, sculptures: 0.45, ack: 0.05}
  Confirm(Interest): {yes: 0.9, no: 0.1}
  Request(Questions): {question: 0.4, no: 0.6}
  Request(Continue): {yes: 0.8, no: 0.2}
  Request(Feedback): {yes: 0.75, no: 0.25}
  Apology(Feedback): {yes: 0.75, no: 0.25}

# P(visitor gesture | robot's gesture) when the visitor reacts rather than making its own gesture: greetings are
# returned, a handshake taken, a nod sometimes nodded back; otherwise mostly nothing (`same` mirrors the robot).
gesture_responses:
  default: {None: 0.7, NodYes: 0.2, same: 0.1}
  Wave: {Wave: 0.6, None: 0.4}
  Bow: {Bow: 0.5, NodYes: 0.2, None: 0.3}
  HandShake: {HandShake: 0.8, None: 0.2}
  NodYes: {NodYes: 0.4, None: 0.6}
  Beckon: {NodYes: 0.3, None: 0.7}

# Visitors differ: most share the convention of the hand-coded file (a wave to greet, a beckon to lead, open arms to
# present), each departs from it somewhere (its conformity), and each gestures its own way with the expressiveness
# it draws. Where a visitor's preference is its own, it comes from its situation: the speech act of the robot.
users:
  intuitive_gestures: ../baselines/museum_guide_handcoded_gestures.yaml
  conformity: [0.5, 0.9]
  expressiveness: [0.6, 0.95]
  names: [Ada, Bruno, Chen, Dara, Elif, Femi, Greta, Hugo, Ines, Jun]
  initiatives:
    leave: [0.0, 0.03]      # per-turn probability of leaving in the middle of the tour
  preferred_gestures:
    default: {None: 0.4, NodYes: 0.3, OpenArms: 0.3}
    Salutation: {Wave: 0.4, Bow: 0.3, HandShake: 0.3}
    Request: {OpenArms: 0.4, Thinking: 0.3, NodYes: 0.3}
    Confirm: {NodYes: 0.6, Thinking: 0.4}
    Apology: {Shrug: 0.6, NodNo: 0.4}
    Accept: {NodYes: 0.7, OpenArms: 0.3}
    Provide: {PointLeft: 0.3, PointRight: 0.3, Beckon: 0.2, OpenArms: 0.2}
    Express: {OpenArms: 0.5, NodYes: 0.5}
    Acknowledgement: {NodYes: 0.6, None: 0.4}
