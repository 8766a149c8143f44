# @package eval
# The zero-shot table's training objects: tasks whose source and destination are both among them.
categories: [Apple, Bread, Tomato, Lettuce, Pot, Mug]
