# The hand-coded non-verbal baseline of the museum guide: one intuitive gesture for every verbal action, e.g.
# <Salutation(Greeting), Wave>, <Provide(Direction), Beckon>, <Provide(Description), OpenArms>. Each is allowed
# by the constraints wherever its verbal action is.
gestures:
  Salutation(Greeting): Wave
  Request(Name): OpenArms
  Apology(Name): Shrug
  Confirm(Name): NodYes
  Salutation(Name): HandShake
  Request(Interest): OpenArms
  Apology(Interest): Shrug
  Confirm(Interest): NodYes
  Accept(Interest): NodYes
  Provide(TourStart): Beckon
  Provide(Direction): Beckon
  Provide(Description): OpenArms
  Request(Questions): OpenArms
  Provide(Answer): OpenArms
  Express(Enjoyment): OpenArms
  Acknowledgement(Exhibit): NodYes
  Request(Continue): NodYes
  Provide(NextExhibit): Beckon
  Provide(TourEnd): OpenArms
  Request(Feedback): OpenArms
  Apology(Feedback): Shrug
  Salutation(Closing): Wave
