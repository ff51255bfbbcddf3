fn main() {}

// The error is inside the model file: it is reported as error_in_model_file.servo:6:22 (`mm`),
// with the offending line, at the file literal of this invocation.
servo_derive::servo_model!(file = "tests/ui/file/error_in_model_file.servo");
