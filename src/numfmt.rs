//! Numbers in messages: six significant digits, plain when 10⁻⁴ ≤ |x| < 10⁶ and in e-notation
//! otherwise (never 150 digits), and bounds rounded in the direction that keeps them allowed:
//! a printed maximum ([`down`]) or minimum ([`up`]) is itself accepted when typed back.

/// `x` at six significant digits.
pub fn num(x: f64) -> String {
    show(round_sig(x, Dir::Nearest))
}

/// `x` rounded down (towards −∞) at six significant digits: a maximum to print.
pub fn down(x: f64) -> String {
    show(round_sig(x, Dir::Down))
}

/// `x` rounded up (towards +∞) at six significant digits: a minimum to print.
pub fn up(x: f64) -> String {
    show(round_sig(x, Dir::Up))
}

#[derive(Clone, Copy, PartialEq)]
enum Dir {
    Nearest,
    Down,
    Up,
}

fn round_sig(x: f64, dir: Dir) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let round = match dir {
        Dir::Nearest => f64::round,
        Dir::Down => f64::floor,
        Dir::Up => f64::ceil,
    };
    let e = x.abs().log10().floor() as i32 - 5;
    let r = if e < 0 {
        let s = 10f64.powi(-e);
        round(x * s) / s
    } else {
        let s = 10f64.powi(e);
        round(x / s) * s
    };
    // The scaling itself rounds: keep x itself if the result went the wrong way.
    let wrong = match dir {
        Dir::Nearest => false,
        Dir::Down => r > x,
        Dir::Up => r < x,
    };
    if wrong || !r.is_finite() {
        x
    } else {
        r
    }
}

fn show(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e6).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_digits_and_bounds_that_stay_allowed() {
        assert_eq!(num(0.001911424775453013), "0.00191142");
        assert_eq!(num(6.0444558665074e149), "6.04446e149");
        assert_eq!(num(128.30005981991684), "128.3");
        assert_eq!(num(0.0), "0");
        for x in [
            0.0076549999,
            0.00382285,
            1.0 / 3.0,
            2.0 / 3.0,
            123456789.0,
            7.7e-9,
        ] {
            assert!(down(x).parse::<f64>().unwrap() <= x, "{x} {}", down(x));
            assert!(up(x).parse::<f64>().unwrap() >= x, "{x} {}", up(x));
            assert!(down(x).len() <= 12, "{}", down(x));
        }
        assert_eq!(down(2.0 / 3.0), "0.666666");
        assert_eq!(up(2.0 / 3.0), "0.666667");
    }
}
