# @package perception.corruption
kind: none
p: 1.0
