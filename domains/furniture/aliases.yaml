# What people call the furniture steps and parts (cdp serve's text box; docs/live.md,
# "What a person types"). Read only by cdp serve: the compile's input hash covers
# domain.pddl, the problem files and the specs, not this file.
#
# A step is spelt as every action word with every spelling of its arguments, at most
# 64 phrases per step: keep the lists short, the common words first.
actions:
  fetch: [get, grab, take, bring, pick up, gather]
  attach: [attach to, fit to, put on, connect to, fit]
  tighten: [tighten with, fasten with, screw with, fasten]
  flip: [turn over, flip over, stand up]
objects:
  seat: [chair seat]
  tabletop: [table top, table]
  front_legs: [front leg]
  back_legs: [back leg, rear legs]
  backrest: [back rest]
  footrest: [foot rest]
  screwdriver: [screw driver]
  allen_key: [allen wrench, hex key]
steps:
  "(flip seat)": [stand the chair up, turn the chair over, stand the stool up]
  "(flip tabletop)": [stand the table up, turn the table over]
labels:
  in-storage: Parts
  at-bench: Workbench
