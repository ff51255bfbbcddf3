// The file form: the error points into the file, and the (renamed) model's uses add none.
servo_derive::servo_model!(file = "tests/ui/cascade/broken_model_file.servo", name = Renamed);

fn main() {
    let p = Renamed { k: 1.0 };
    let _ = p.forward();
}
