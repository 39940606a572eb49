# A small three-person scene that the default database can always play: a group bow, one gesture
# each, and a group cheer (5 events, 6 edges, 2 cycles). The main job falls back to it when the
# three-person fight of examples/three_people.yaml cannot be generated from the database.
version: 1
name: greeting
characters: [Anna, Ben, Carl]
events:
  - {id: hello, verb: bow, subjects: [Anna, Ben, Carl]}
  - {id: beckon, verb: call, subjects: [Anna]}
  - {id: point, verb: guide, subjects: [Ben]}
  - {id: greet, verb: wave, subjects: [Carl]}
  - {id: cheer, verb: raise_hands, subjects: [Anna, Ben, Carl]}
