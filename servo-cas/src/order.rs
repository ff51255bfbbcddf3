//! The canonical total order of expressions.
//!
//! Operands of sums and products are sorted by this order. It is structural: it looks only at
//! node contents (numbers by value, symbols by name in natural order, compound nodes
//! lexicographically), never at ids, hashes or addresses, so a printed expression is the
//! same whatever order it was built in and across processes.
//!
//! Products are compared by their list of non-constant factors (a non-product `a` counts as
//! the list `[a]`), then by coefficient; powers by base, then exponent (`a` counts as `a^1`).
//! So like terms sit together and sums read lexicographically: `x + x*y + x^2 + y`.

use std::cmp::Ordering;

use crate::cas::Cas;
use crate::expr::{ExprId, Node};
use crate::number::Rational;

impl Cas {
    /// The canonical order of two expressions.
    pub fn cmp_canonical(&self, a: ExprId, b: ExprId) -> Ordering {
        if a == b {
            return Ordering::Equal;
        }
        match (self.node(a), self.node(b)) {
            (Node::Num(x), Node::Num(y)) => return x.cmp(y),
            (Node::Mul(_), _) | (_, Node::Mul(_)) => return self.cmp_as_products(a, b),
            _ => {}
        }
        self.cmp_factor(a, b)
    }

    fn product_view(&self, a: ExprId) -> (Factors<'_>, Option<&Rational>) {
        match self.node(a) {
            Node::Mul(fs) => match self.node(fs[0]) {
                Node::Num(c) => (Factors::Many(&fs[1..]), Some(c)),
                _ => (Factors::Many(&fs[..]), None),
            },
            Node::Num(c) => (Factors::Many(&[]), Some(c)),
            _ => (Factors::One([a]), None),
        }
    }

    fn cmp_as_products(&self, a: ExprId, b: ExprId) -> Ordering {
        let (fa, ca) = self.product_view(a);
        let (fb, cb) = self.product_view(b);
        let (fa, fb) = (fa.as_slice(), fb.as_slice());
        for (x, y) in fa.iter().zip(fb) {
            let o = self.cmp_factor(*x, *y);
            if o != Ordering::Equal {
                return o;
            }
        }
        fa.len().cmp(&fb.len()).then_with(|| {
            let one = crate::number::int(1);
            ca.unwrap_or(&one).cmp(cb.unwrap_or(&one))
        })
    }

    /// Order of two non-product expressions (factors).
    fn cmp_factor(&self, a: ExprId, b: ExprId) -> Ordering {
        if a == b {
            return Ordering::Equal;
        }
        let (ba, ea) = self.power_view(a);
        let (bb, eb) = self.power_view(b);
        if ba != a || bb != b {
            return self
                .cmp_leaf(ba, bb)
                .then_with(|| self.cmp_exponent(ea, eb));
        }
        self.cmp_leaf(a, b)
    }

    fn power_view(&self, a: ExprId) -> (ExprId, Option<ExprId>) {
        match self.node(a) {
            Node::Pow(b, e) => (*b, Some(*e)),
            _ => (a, None),
        }
    }

    fn cmp_exponent(&self, a: Option<ExprId>, b: Option<ExprId>) -> Ordering {
        match (a, b) {
            (None, None) => Ordering::Equal,
            (Some(x), Some(y)) => self.cmp_canonical(x, y),
            (Some(x), None) => self.cmp_with_one(x),
            (None, Some(y)) => self.cmp_with_one(y).reverse(),
        }
    }

    fn cmp_with_one(&self, x: ExprId) -> Ordering {
        match self.node(x) {
            Node::Num(r) => r.cmp(&crate::number::int(1)),
            _ => Ordering::Greater,
        }
    }

    fn kind_rank(node: &Node) -> u8 {
        match node {
            Node::Num(_) => 0,
            Node::Pi => 1,
            Node::Sym(_) => 2,
            Node::Pow(..) => 3,
            Node::Mul(_) => 4,
            Node::Add(_) => 5,
            Node::Func(..) => 6,
            Node::Undefined => 7,
        }
    }

    /// Order by kind, then contents, without the product and power views.
    fn cmp_leaf(&self, a: ExprId, b: ExprId) -> Ordering {
        if a == b {
            return Ordering::Equal;
        }
        let (na, nb) = (self.node(a), self.node(b));
        let by_rank = Self::kind_rank(na).cmp(&Self::kind_rank(nb));
        if by_rank != Ordering::Equal {
            return by_rank;
        }
        match (na, nb) {
            (Node::Num(x), Node::Num(y)) => x.cmp(y),
            (Node::Sym(x), Node::Sym(y)) => natural_cmp(self.symbol_name(*x), self.symbol_name(*y)),
            (Node::Add(xs), Node::Add(ys)) | (Node::Mul(xs), Node::Mul(ys)) => {
                self.cmp_lists(xs, ys)
            }
            (Node::Pow(b1, e1), Node::Pow(b2, e2)) => self
                .cmp_canonical(*b1, *b2)
                .then_with(|| self.cmp_canonical(*e1, *e2)),
            (Node::Func(f1, x1), Node::Func(f2, x2)) => {
                f1.cmp(f2).then_with(|| self.cmp_canonical(*x1, *x2))
            }
            _ => Ordering::Equal,
        }
    }

    fn cmp_lists(&self, xs: &[ExprId], ys: &[ExprId]) -> Ordering {
        for (x, y) in xs.iter().zip(ys) {
            let o = self.cmp_canonical(*x, *y);
            if o != Ordering::Equal {
                return o;
            }
        }
        xs.len().cmp(&ys.len())
    }
}

/// The non-constant factors of an expression seen as a product.
enum Factors<'a> {
    Many(&'a [ExprId]),
    One([ExprId; 1]),
}

impl Factors<'_> {
    fn as_slice(&self) -> &[ExprId] {
        match self {
            Factors::Many(s) => s,
            Factors::One(one) => one,
        }
    }
}

/// Compare names so that embedded integers sort by value: `x[2] < x[10]`, `m2 < m10`.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.iter().take_while(|c| c.is_ascii_digit()).count();
                let db = b.iter().take_while(|c| c.is_ascii_digit()).count();
                let (na, nb) = (trim_zeros(&a[..da]), trim_zeros(&b[..db]));
                let o = na
                    .len()
                    .cmp(&nb.len())
                    .then_with(|| na.cmp(nb))
                    .then(da.cmp(&db));
                if o != Ordering::Equal {
                    return o;
                }
                a = &a[da..];
                b = &b[db..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                a = &a[1..];
                b = &b[1..];
            }
        }
    }
}

fn trim_zeros(d: &[u8]) -> &[u8] {
    let k = d.iter().take_while(|c| **c == b'0').count();
    &d[k..]
}

#[cfg(test)]
mod tests {
    use super::natural_cmp;
    use std::cmp::Ordering;

    #[test]
    fn natural_order_of_names() {
        assert_eq!(natural_cmp("x[2]", "x[10]"), Ordering::Less);
        assert_eq!(natural_cmp("m10", "m2"), Ordering::Greater);
        assert_eq!(natural_cmp("alpha", "beta"), Ordering::Less);
        assert_eq!(natural_cmp("x", "x1"), Ordering::Less);
        assert_eq!(natural_cmp("x01", "x1"), Ordering::Greater);
    }
}
