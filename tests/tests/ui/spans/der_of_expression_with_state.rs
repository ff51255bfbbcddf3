fn main() {}

servo_derive::servo_model! {
    model M {
        states { w }
        inputs { u }
        dynamics { der(w) = -der(2 * w) + u }
        outputs { z = w }
    }
}
