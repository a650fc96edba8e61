# What people call the kitchen's steps and things (cdp serve's text box; docs/live.md,
# "What a person types"). Read only by cdp serve: the compile's input hash covers
# domain.pddl, the problem files and the specs, not this file.
#
# A step is spelt as every action word with every spelling of its arguments, at most
# 64 phrases per step (the rest are dropped): keep the lists short, the common words
# first. Words such as "in" or "to" are part of what is said ("put the oats in the
# pan"), so the action words carry them.
actions:
  gather: [get, grab, fetch, take, bring, pick up]
  pour: [put in, add to, pour into, pour in, put, add]
  mix: [stir, mix up]
  cook: [fry, heat, boil]
  turn_on: [switch on, turn on, start]
  collect_water: [fill, fill up]
  blend: [whizz, puree]
  reduce_heat: [turn down, lower]
  serve: [plate up, dish up, serve up]
objects:
  oats: [oat]
  chocolate_chips: [chocolate, choc chips]
  strawberries: [strawberry]
  blueberries: [blueberry]
  bananas: [banana]
  tomato: [tomatoes]
  cucumber: [cucumbers]
  carrot: [carrots]
  onion: [onions]
  nuts: [nut]
  measuring_cup: [cup, jug]
  serving_spoon: [big spoon, wooden spoon]
  eating_spoon: [small spoon, teaspoon]
  pan: [pot, saucepan]
  stove: [hob, cooker]
  bowl: [serving bowl]
  glass: [tumbler]
steps:
  "(collect_water measuring_cup)": [get some water, fill the cup with water, water from the sink]
  "(reduce_heat stove)": [turn the heat down, lower the heat, let it simmer]
  "(turn_on stove)": [turn the stove on, light the stove]
  "(turn_on blender)": [turn the blender on, switch the blender on]
  "(blend blender)": [blend it, run the blender]
  "(serve pan)": [serve the oatmeal, dish up the oatmeal, serve the stew, serve the pasta]
  "(serve blender)": [serve the smoothie, pour out the smoothie]
  "(mix bowl)": [mix the salad, toss the salad, stir the parfait]
labels:
  in-storage: Shelf
  at-workspace: Workspace
