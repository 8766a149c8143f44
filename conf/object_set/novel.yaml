# @package eval
# The zero-shot table's held-out objects: tasks whose source and destination are both among them.
categories: [Potato, Pan, Egg, Spatula, Cup, SoapBottle]
