# A museum guide: a robot welcomes a visitor, learns their name and whether they came for the paintings or the
# sculptures, leads them to the exhibits one after another (pointing the way, presenting each piece, answering
# their questions), and asks at the end whether they enjoyed the tour. The second domain shipped with hmarl,
# designed for it (not from the paper): three levels of subtasks, and gestures that matter to its visitors, who
# each have their own preferred way to be greeted, led and shown (configs/sim/museum_guide_users.yaml).
# docs/museum-guide.md describes it and its results; docs/domain-format.md the format.
domain: museum_guide
description: A robot guide welcomes a visitor, leads a tour of two exhibits, answers questions, says goodbye.

variables:
  Greeting: [none, greeted, closing]
  VisitorName: [unknown, filled, known]
  ConfScore: [null, 0.25, 0.5, 0.75, 1.0]
  Confirmed: [null, no, yes]
  Interest: [unknown, paintings, sculptures]
  Tour: [notStarted, touring, finished, left]
  Exhibit: [unseen, reached, described, questioned, answered, noQuestions, done]
  MoreExhibits: [yes, no]
  Enjoyed: [unknown, yes, no]
  Shown: {values: [e0, e1], hidden: true}

confidence: ConfScore
no_gesture: None

nonverbal_actions:
  Wave: waves hello or goodbye
  Bow: bows slightly
  HandShake: offers a handshake
  PointLeft: points to the left
  PointRight: points to the right
  Beckon: beckons the visitor to follow
  OpenArms: opens both arms towards the exhibit
  NodYes: nods
  NodNo: shakes the head
  Thinking: puts a hand to the chin
  Shrug: shrugs apologetically
  None: makes no gesture

nonverbal_groups:
  greet: [Wave, Bow, HandShake]
  lead: [PointLeft, PointRight, Beckon]
  present: [OpenArms, PointLeft, PointRight]
  listen: [NodYes, Thinking, OpenArms]
  sorry: [Shrug, NodNo]

user_acts:
  name: "My name is {name}."
  yes: "Yes."
  no: "No."
  paintings: "The paintings, please."
  sculptures: "I would like to see the sculptures."
  question: "Who made it?"
  leave: "Sorry, I have to go now."
  ack: "Okay."

# A visitor may leave at any moment of the tour.
user_initiatives:
  leave:
    when: {Tour: touring}
    effects: {Tour: left, ConfScore: null}

verbal_actions:
  Salutation(Greeting):
    say: "Welcome to the museum! I am your guide today. What is your name?"
    effects: {Greeting: greeted}
    responses:
      name: {VisitorName: filled, Confirmed: null}
  Request(Name):
    say: "May I ask your name?"
    responses:
      name: {VisitorName: filled, Confirmed: null}
  Apology(Name):
    say: "Sorry, I did not catch your name. What is it?"
    responses:
      name: {VisitorName: filled, Confirmed: null}
  Confirm(Name):
    say: "Did you say {name}?"
    responses:
      yes: {VisitorName: known, Confirmed: yes}
      no: {VisitorName: unknown, Confirmed: no}
  Salutation(Name):
    say: "Nice to meet you, {name}."
    effects: {VisitorName: known}
  Request(Interest):
    say: "Would you like to see our paintings or our sculptures?"
    responses:
      paintings: {Interest: paintings, Confirmed: null}
      sculptures: {Interest: sculptures, Confirmed: null}
  Apology(Interest):
    say: "Sorry, I did not understand. Paintings or sculptures?"
    responses:
      paintings: {Interest: paintings, Confirmed: null}
      sculptures: {Interest: sculptures, Confirmed: null}
  Confirm(Interest):
    say: "Did I understand you right?"
    responses:
      yes: {Confirmed: yes}
      no: {Interest: unknown, Confirmed: no}
  Accept(Interest):
    say: "A wonderful choice."
    effects: {Confirmed: yes, ConfScore: null}
  Provide(TourStart):
    say: "Let us begin the tour. Please follow me."
    effects: {Tour: touring}
  Provide(Direction):
    say: "This way, please."
    effects: {Exhibit: reached}
  Provide(Description):
    say: "Here is one of our finest pieces, made in the year 1890."
    effects: {Exhibit: described}
  Request(Questions):
    say: "Do you have a question about it?"
    responses:
      question: {Exhibit: questioned}
      no: {Exhibit: noQuestions}
  Provide(Answer):
    say: "Good question! An artist of this city made it, in a single summer."
    effects: {Exhibit: answered}
  Express(Enjoyment):
    say: "I hope you liked this one."
    effects: &exhibit_done
      - {set: {Exhibit: done}}
      - {when: {Shown: e0}, set: {Shown: e1}}
      - {when: {Shown: e1}, set: {MoreExhibits: no}}
  Acknowledgement(Exhibit):
    say: "Very well."
    effects: *exhibit_done
  Request(Continue):
    say: "Shall we see the next one?"
    responses:
      yes: {Exhibit: unseen}
      no: {Tour: finished}
  Provide(NextExhibit):
    say: "Let us move on to the next piece."
    effects: {Exhibit: unseen}
  Provide(TourEnd):
    say: "That was the last piece of our tour."
    effects: {Tour: finished}
  Request(Feedback):
    say: "Did you enjoy the tour?"
    responses:
      yes: {Enjoyed: yes}
      no: {Enjoyed: no}
  Apology(Feedback):
    say: "Sorry, I did not hear you. Did you enjoy the tour?"
    responses:
      yes: {Enjoyed: yes}
      no: {Enjoyed: no}
  Salutation(Closing):
    say: "Thank you for your visit, goodbye!"
    effects: {Greeting: closing}

x-low-confidence: &low_confidence [0.25, 0.5]

subtasks:
  root:
    id: [0, 0]
    description: welcome, tour, goodbye
    variables: [Greeting, Tour, Enjoyed]
    verbal: [Salutation(Closing)]
    nonverbal: [greet, None]
    children: [welcome, tour, goodbye]
    terminal: {Greeting: closing}
    constraints:
      - when: {Greeting: none}
        children: [welcome]
      - when: {Greeting: greeted, Tour: notStarted}
        children: [tour]
      - when: {Tour: [finished, left], Enjoyed: unknown}
        children: [goodbye]
      - when: {Enjoyed: [yes, no]}
        verbal: [Salutation(Closing)]
        nonverbal: [greet, None]

  welcome:
    id: [1, 0]
    description: greeting, the visitor's name, what they came to see
    variables: [Greeting, VisitorName, Interest, ConfScore, Confirmed]
    verbal: [Salutation(Greeting), Request(Name), Apology(Name), Confirm(Name), Salutation(Name), Request(Interest),
             Apology(Interest), Confirm(Interest), Accept(Interest)]
    nonverbal: [greet, listen, sorry, OpenArms, None]
    terminal: {Interest: [paintings, sculptures], Confirmed: yes}
    constraints:
      - when: {Greeting: none}
        verbal: [Salutation(Greeting)]
        nonverbal: [greet, None]
      - when: {Greeting: greeted, VisitorName: unknown}
        verbal: [Request(Name), Apology(Name)]
        nonverbal: [listen, sorry, None]
      - when: {VisitorName: filled}
        verbal: [Confirm(Name), Salutation(Name)]
        nonverbal: [listen, greet, None]
      - when: {VisitorName: known, Interest: unknown}
        verbal: [Request(Interest), Apology(Interest)]
        nonverbal: [OpenArms, listen, sorry, None]
      - when: {VisitorName: known, Interest: [paintings, sculptures], Confirmed: null, ConfScore: *low_confidence}
        verbal: [Confirm(Interest)]
        nonverbal: [listen, None]
      - when: {VisitorName: known, Interest: [paintings, sculptures], Confirmed: [null, no]}
        verbal: [Accept(Interest)]
        nonverbal: [listen, OpenArms, None]

  tour:
    id: [1, 1]
    description: the exhibits one after another, until there are no more or the visitor wants no more
    variables: [Tour, Exhibit, MoreExhibits]
    verbal: [Provide(TourStart), Request(Continue), Provide(NextExhibit), Provide(TourEnd)]
    nonverbal: [lead, listen, OpenArms, None]
    children: [show_exhibit]
    terminal: {Tour: [finished, left]}
    constraints:
      - when: {Tour: notStarted}
        verbal: [Provide(TourStart)]
        nonverbal: [lead, OpenArms, None]
      - when: {Tour: touring, Exhibit: unseen}
        children: [show_exhibit]
      - when: {Tour: touring, Exhibit: done, MoreExhibits: yes}
        verbal: [Request(Continue), Provide(NextExhibit)]
        nonverbal: [lead, listen, None]
      - when: {Tour: touring, Exhibit: done, MoreExhibits: no}
        verbal: [Provide(TourEnd)]
        nonverbal: [OpenArms, None]

  show_exhibit:
    id: [2, 0]
    description: lead the visitor to one exhibit, present it, answer a question about it
    variables: [Exhibit]
    verbal: [Provide(Direction), Provide(Description), Request(Questions), Provide(Answer), Express(Enjoyment),
             Acknowledgement(Exhibit)]
    nonverbal: [lead, present, listen, None]
    terminal: {Exhibit: done}
    constraints:
      - when: {Exhibit: unseen}
        verbal: [Provide(Direction)]
        nonverbal: [lead, None]
      - when: {Exhibit: reached}
        verbal: [Provide(Description)]
        nonverbal: [present, None]
      - when: {Exhibit: described}
        verbal: [Request(Questions)]
        nonverbal: [listen, None]
      - when: {Exhibit: questioned}
        verbal: [Provide(Answer)]
        nonverbal: [present, listen, None]
      - when: {Exhibit: [answered, noQuestions]}
        verbal: [Express(Enjoyment), Acknowledgement(Exhibit)]
        nonverbal: [OpenArms, NodYes, None]

  goodbye:
    id: [1, 2]
    description: whether the visitor enjoyed the tour
    variables: [Enjoyed]
    verbal: [Request(Feedback), Apology(Feedback)]
    nonverbal: [listen, sorry, None]
    terminal: {Enjoyed: [yes, no]}
    constraints:
      - when: {Enjoyed: unknown}
        verbal: [Request(Feedback), Apology(Feedback)]
        nonverbal: [listen, sorry, None]

# A visitor who leaves in the middle of an exhibit ends the tour there.
transitions:
  - name: visitor_leaves
    from: [show_exhibit]
    when: {Tour: left}
    to: tour

reward:
  events:
    enjoyed: {value: 10, entering: {Enjoyed: yes}}   # the visitor says they enjoyed the tour
  terminal: 10
  repeated_state: -10
  imitation: 1
