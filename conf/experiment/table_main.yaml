# @package _global_
# The paper's main table (rows 1-8, random and the expert beside them): the agents pipeline's evaluations of
# its shipped policies (objdis agents run trains, ships and evaluates what is missing).
experiment:
  name: table_main
  table: main
  title: "main table: SR (%)"
  source: agents
  rows: [nomask, mdm-pred, locmdm-pred, mvole-pred, mdm-gt, locmdm-gt, armpointnav-gt, mvole-gt, random, expert]
