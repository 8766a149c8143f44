# @package _global_
# The numbers the paper gives in its text: the share of frames with the source (43.9%) and the destination
# (10.5%) visible, the segmenter missing the object in 70.5% of the frames where it is visible, the source
# visible at the start in 13.9% of episodes; ours from the agents' evaluations of m-VOLE (GT and predicted masks).
experiment:
  name: table_qualitative
  table: qualitative
  title: "the paper's qualitative numbers (%)"
  source: agents
  rows: [mvole-gt, mvole-pred]
  strips: 1             # and the paper's qualitative figure: each row's first test task drawn over time
                        # (strip_<row>.png: egocentric frames with the mask and the estimate, the top-down map)
