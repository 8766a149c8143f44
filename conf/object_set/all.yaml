# @package eval
# Every test task (no category filter): eval.categories' default, null.
