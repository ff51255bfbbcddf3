fn main() {}

servo_derive::servo_model! {
    model M {
        states { w }
        inputs { u }
        dynamics { der(w) = sin(u) }
        outputs { z = w }
    }
}
