fn main() {}

servo_derive::servo_model!(file = 42);
