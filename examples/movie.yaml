# Movie (paper §7; Table 3: 2 persons, 12 event nodes, 17 edges, 6 cycles): a two-person exchange in
# the spirit of the fight in Snatch (2000), where "two guys point, yell, punch, kick, grab, and throw
# each other" -- here with the verbs our database has: point (guide), yell (call), answer (respond),
# punch, kick, slash, throw and a dodging jump.
version: 1
name: movie
description: >-
  Tony points at Boris; Boris yells back. Tony punches him in the head, Boris kicks him in the
  stomach, Tony punches him in the head again. Boris throws a bottle at Tony, who catches it and waves it
  off. Boris slashes at Tony's chest; Tony jumps back. Boris answers with a shout and punches Tony in
  the head, and Tony knocks him down.
characters: [Tony, Boris]
events:
  - {id: point, verb: guide, subjects: [Tony]}
  - {id: yell, verb: call, subjects: [Boris]}
  - {id: punch_1, verb: punch, subjects: [Tony], objects: [Boris], phrases: {body_part: head, strength: medium}}
  - {id: kick_1, verb: kick, subjects: [Boris], objects: [Tony], phrases: {body_part: stomach}}
  - {id: punch_2, verb: punch, subjects: [Tony], objects: [Boris], phrases: {body_part: head}}   # every punch we have lands on the head
  - {id: bottle, verb: throw, subjects: [Boris], objects: [Tony]}
  - {id: shrug, verb: wave, subjects: [Tony]}
  - {id: slash_1, verb: slash, subjects: [Boris], objects: [Tony], phrases: {body_part: chest, strength: low}}
  - {id: dodge, verb: jump, subjects: [Tony]}
  - {id: shout, verb: respond, subjects: [Boris]}
  - {id: punch_3, verb: punch, subjects: [Boris], objects: [Tony], phrases: {body_part: head, strength: low}}
  - {id: knockout, verb: punch, subjects: [Tony], objects: [Boris], phrases: {body_part: head, strength: high}}
