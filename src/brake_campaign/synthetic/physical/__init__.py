"""Physical simulation of one ABS full braking of the test car, with known truth."""
