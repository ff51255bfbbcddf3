fn main() {}

servo_derive::servo_model! {
    modl M {
        coordinates { x }
    }
}
