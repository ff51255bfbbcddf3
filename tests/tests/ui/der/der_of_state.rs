fn main() {}

servo_derive::servo_model! {
    model M {
        states { w }
        inputs { u }
        dynamics { der(w) = -der(w) + u }
        outputs { z = w }
    }
}
