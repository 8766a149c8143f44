# @package eval
# Every test task (no category filter).
categories: null
