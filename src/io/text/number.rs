//! A fast path for reading plain decimal numbers, exact, with std's parser behind it.
//!
//! A number `[+-]digits[.digits][(e|E)[+-]digits]` with at most 19 digits has a decimal
//! significand `w` that fits a u64 and a value `w · 10^e`. When `w ≤ 2^53` and
//! `|e| ≤ 22`, both `w` and `10^|e|` are exact doubles, so one IEEE multiply or divide,
//! which rounds once, gives the correctly rounded value: Clinger's fast path ("How to read
//! floating point numbers accurately", PLDI 1990), the first step of std's own `dec2flt`.
//! Anything else (more digits, larger exponents, `inf`, `nan`, malformed text) returns
//! `None` and the caller asks `str::parse`, so every result is the one std gives.
//!
//! Writing with a fixed number of decimals ([`push_fixed`]) has the same shape the other
//! way round: one multiply by an exact power of ten, an integer, and std's `{:.N}` behind it
//! whenever that one rounding could have changed the result.

/// The exact powers of ten a double holds: 10^0 ..= 10^22.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parses the number at the start of `b`; returns its value and where it ends, or `None`
/// when the fast path does not apply (the caller then parses the whole token with std). The
/// caller checks that the number ends where the token does.
#[inline(always)]
pub(crate) fn parse_prefix(b: &[u8]) -> Option<(f64, usize)> {
    if let Some(r) = parse_unit(b) {
        return Some(r);
    }
    parse_general(b)
}

/// [`parse_prefix`] for the commonest shape, `[-]i.f` with 1 to 7 integer digits, 1 to 10
/// fraction digits and no exponent (f32 values printed shortest, coordinates of most
/// scans), when 20 bytes are in reach: reads at fixed offsets of one 20-byte window, the
/// integer digits (one, or a word of them) and one word of fraction digits and at most two
/// digits after it, with none of the general path's branches for signs and exponents. The
/// value is the general path's: the same significand `w = i·10^k + f` (at most 17 digits;
/// above 2^53 declines, as there) divided by the same exact `10^k` (k ≤ 10), one rounding.
/// Anything else (`+`, no integer or no fraction digit, an 8th integer or 11th fraction
/// digit, an exponent, fewer than 20 bytes) returns `None` for the general path.
#[inline(always)]
fn parse_unit(b: &[u8]) -> Option<(f64, usize)> {
    let b: &[u8; 20] = b.get(..20)?.try_into().ok()?;
    let word = |at: usize| {
        let mut w = [0u8; 8];
        w.copy_from_slice(&b[at..at + 8]);
        u64::from_le_bytes(w)
    };
    let neg = b[0] == b'-';
    let i = usize::from(neg);
    // One integer digit (values below 10) without a word; more as a word.
    let (ni, int) = if b[i + 1] == b'.' {
        let d = b[i].wrapping_sub(b'0');
        if d > 9 {
            return None;
        }
        (1, u64::from(d))
    } else {
        let (n, d) = leading_digits(word(i));
        if n == 0 || n == 8 || b[i + n] != b'.' {
            return None;
        }
        (n, d)
    };
    let p = i + ni + 1;
    let (n, f) = leading_digits(word(p));
    let mut w = int * POW10_U64[n] + f;
    let mut end = p + n;
    if n == 8 {
        for _ in 0..2 {
            let d = b[end].wrapping_sub(b'0');
            if d > 9 {
                break;
            }
            w = w * 10 + u64::from(d);
            end += 1;
        }
        if b[end].is_ascii_digit() {
            return None;
        }
    }
    if n == 0 || b[end] | 0x20 == b'e' || w > 1 << 53 {
        return None;
    }
    // At most 2^53: exact as i64, one signed conversion (u64 takes five instructions on
    // x86-64).
    let v = w as i64 as f64 / POW10[end - p];
    Some((if neg { -v } else { v }, end))
}

/// [`parse_prefix`] for every shape.
#[inline(always)]
fn parse_general(b: &[u8]) -> Option<(f64, usize)> {
    let mut i = 0;
    let neg = match b.first() {
        Some(b'-') => {
            i = 1;
            true
        }
        Some(b'+') => {
            i = 1;
            false
        }
        _ => false,
    };
    let mut w = 0u64;
    // Digits before the point, and whether a point follows them. One digit and a point
    // (|v| < 10: normals, unit-scaled data) need no word to be read.
    let (int, point) = match (b.get(i), b.get(i + 1)) {
        (Some(&c), Some(&b'.')) if c.is_ascii_digit() => {
            w = u64::from(c - b'0');
            i += 1;
            (1, true)
        }
        _ => {
            let s = i;
            i = digits(b, i, &mut w);
            (i - s, b.get(i) == Some(&b'.'))
        }
    };
    let mut frac = 0;
    if point {
        i += 1;
        let f = i;
        i = digits(b, i, &mut w);
        frac = i - f;
    }
    // More than 19 digits may have wrapped; none is not a number.
    if !(1..=19).contains(&(int + frac)) {
        return None;
    }
    // At most 19: no overflow.
    let mut e = -(frac as i32);
    if let Some(&c) = b.get(i)
        && c | 0x20 == b'e'
    {
        i += 1;
        let eneg = match b.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let s = i;
        let mut x = 0i32;
        while let Some(&c) = b.get(i) {
            let d = c.wrapping_sub(b'0');
            if d > 9 || i - s == 4 {
                break;
            }
            x = x * 10 + i32::from(d);
            i += 1;
        }
        // No exponent digits, or five or more: std decides.
        if i == s || b.get(i).is_some_and(u8::is_ascii_digit) {
            return None;
        }
        e += if eneg { -x } else { x };
    }
    if w > 1 << 53 {
        return None;
    }
    // At most 2^53: exact either way; as i64, one signed conversion.
    let v = w as i64 as f64;
    let v = if w == 0 {
        0.0
    } else if e >= 0 {
        v * *POW10.get(e as usize)?
    } else {
        v / *POW10.get(e.unsigned_abs() as usize)?
    };
    Some((if neg { -v } else { v }, i))
}

/// Appends exactly what `format!("{v:.p}")` writes. The fast path: `s = |v| · 10^p`, one
/// IEEE multiply of exact operands, lies within half an ulp of the exact product `S`, so
/// when the fraction of `s` is more than an ulp (bounded by `s · 2^-52`) away from one
/// half, `S` and `s` round to the same integer `n`, and `n`'s digits with the point `p`
/// places from the right are the correctly rounded decimal std writes (ties, which only
/// std's exact arithmetic can settle, never reach the fast path). Too large an `s`
/// (above 2^52, where integers stop being exact), `p > 22`, NaN and infinities go to std.
pub(crate) fn push_fixed(out: &mut Vec<u8>, v: f64, p: u8) {
    if !push_fixed_fast(out, v, p) {
        use std::io::Write as _;
        let _ = write!(out, "{v:.*}", usize::from(p));
    }
}

#[inline]
fn push_fixed_fast(out: &mut Vec<u8>, v: f64, p: u8) -> bool {
    let Some(&scale) = POW10.get(usize::from(p)) else { return false };
    let s = v.abs() * scale;
    // NaN fails this test too.
    if s.partial_cmp(&((1u64 << 52) as f64)) != Some(std::cmp::Ordering::Less) {
        return false;
    }
    let fl = s.floor();
    // Exact: `fl ≤ s < fl + 1` with both below 2^52.
    let d = s - fl;
    if (d - 0.5).abs() <= s * f64::EPSILON {
        return false;
    }
    let mut n = fl as u64 + u64::from(d > 0.5);
    // Backwards into a buffer: `p` decimals, the point, then at least one integer digit.
    let mut buf = [0u8; 48];
    let mut i = buf.len();
    for _ in 0..p {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
    }
    if p > 0 {
        i -= 1;
        buf[i] = b'.';
    }
    loop {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    // std writes the sign of every negative value, -0.0 and values rounding to zero too.
    if v.is_sign_negative() {
        i -= 1;
        buf[i] = b'-';
    }
    out.extend_from_slice(&buf[i..]);
    true
}

/// 10^0 ..= 10^8 as integers, to append up to eight digits to a significand.
const POW10_U64: [u64; 9] =
    [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000, 100_000_000];

/// Appends the run of ASCII digits at `b[i..]` to `w` (wrapping: the caller counts the
/// digits) and returns where the run ends. Eight bytes at a time while eight remain, so a
/// number inside a longer line (the next field after it) is read in one or two steps.
/// After eight digits the next two bytes are read one by one first: f32 data printed
/// shortest has 9–10 significant digits, and a word for the last one or two costs more.
#[inline(always)]
fn digits(b: &[u8], mut i: usize, w: &mut u64) -> usize {
    while let Some(eight) = b.get(i..i + 8) {
        let (n, d) = leading_digits(u64::from_le_bytes(eight.try_into().unwrap_or_default()));
        *w = w.wrapping_mul(POW10_U64[n]).wrapping_add(d);
        i += n;
        if n < 8 {
            return i;
        }
        for _ in 0..2 {
            match b.get(i).map(|c| c.wrapping_sub(b'0')) {
                Some(d @ 0..=9) => {
                    *w = w.wrapping_mul(10).wrapping_add(u64::from(d));
                    i += 1;
                }
                _ => return i,
            }
        }
    }
    while let Some(&c) = b.get(i) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        *w = w.wrapping_mul(10).wrapping_add(u64::from(d));
        i += 1;
    }
    i
}

/// How many of the bytes of the little-endian word `v` are ASCII digits before the first
/// byte that is not (0 ..= 8, the first byte in the low byte), and their value. The SWAR
/// steps of Lemire's "Fast float parsing in practice" (2021): a byte below '0' borrows
/// into its top bit, one above '9' carries into it; the digits are then moved to the top
/// of the word (zeros, that is leading zero digits, below them) and combined pairwise.
/// Borrows and carries only move upwards, from the first non-digit byte into bytes that
/// the shift drops, so the digits before it are exact.
#[inline(always)]
fn leading_digits(v: u64) -> (usize, u64) {
    let x = v.wrapping_sub(0x3030_3030_3030_3030);
    let y = v.wrapping_add(0x4646_4646_4646_4646);
    let bad = (x | y) & 0x8080_8080_8080_8080;
    let n = (bad.trailing_zeros() / 8) as usize;
    if n == 0 {
        return (0, 0);
    }
    let x = x << (64 - 8 * n as u32);
    let x = (x.wrapping_mul(10)).wrapping_add(x >> 8) & 0x00ff_00ff_00ff_00ff;
    let x = (x.wrapping_mul(100)).wrapping_add(x >> 16) & 0x0000_ffff_0000_ffff;
    (n, (x.wrapping_mul(10_000)).wrapping_add(x >> 32) & 0xffff_ffff)
}

/// The value of a whole token: the fast path when it covers the token, std's parser
/// otherwise (`None` for what std refuses).
#[inline]
pub(crate) fn parse(tok: &str) -> Option<f64> {
    match parse_prefix(tok.as_bytes()) {
        Some((v, end)) if end == tok.len() => Some(v),
        _ => tok.parse().ok(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Marsaglia's xorshift64: the tests' reproducible stream of bit patterns.
    fn xorshift(s: &mut u64) -> u64 {
        *s ^= *s << 13;
        *s ^= *s >> 7;
        *s ^= *s << 17;
        *s
    }

    fn same(tok: &str) {
        let want = tok.parse::<f64>().ok();
        let got = parse(tok);
        assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{tok:?}: {got:?} vs {want:?}");
    }

    #[test]
    fn agrees_with_std_on_edge_cases() {
        for t in [
            "0",
            "-0",
            "+0",
            "-0.0",
            "0.0",
            "00000",
            "-0e5",
            "0e-999",
            "1",
            "-1",
            "+1",
            "1.",
            ".5",
            "-.5",
            ".",
            "-",
            "+",
            "",
            "e5",
            "1e",
            "1e+",
            "1e-",
            "1E5",
            "1e22",
            "1e23",
            "1e-22",
            "1e-23",
            "123.456e-3",
            "9007199254740992",
            "9007199254740993",
            "9007199254740991.5",
            "1234567890123456789",
            "12345678901234567890",
            "0.1234567890123456789",
            "0.12345678901234567",
            "-0.026014637",
            "0.11257821",
            "1.7976931348623157e308",
            "1.8e308",
            "4.9e-324",
            "2.2250738585072011e-308",
            "2.2250738585072014e-308",
            "1e-400",
            "1e0400",
            "1e00022",
            "1.5x",
            "1.5.3",
            "1e5x",
            "inf",
            "-inf",
            "NaN",
            "infinity",
            "0x10",
            " 1",
            "1 ",
            "1_000",
            "٣",
            "1e+0022",
            "123456789012345678e-22",
            "0.000000000000000000001",
            "9999999999999999999",
            "99999999999999999999e-5",
            "3.0e-1",
            "1e-7",
            "-1E-05",
            "5e-324",
            "1e-320",
        ] {
            same(t);
        }
    }

    #[test]
    fn agrees_with_std_on_shortest_and_fixed_digits() {
        // Round trips of pseudo-random doubles of every magnitude, as std prints them
        // (shortest digits, plain and scientific) and with fixed decimals.
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for i in 0..200_000 {
            let v = f64::from_bits(xorshift(&mut s));
            if !v.is_finite() {
                continue;
            }
            let small = (s >> 11) as f64 / (1u64 << 53) as f64 * 10f64.powi((i % 40) - 20);
            for x in [v, small, -small, small as f32 as f64] {
                same(&format!("{x}"));
                same(&format!("{x:e}"));
                same(&format!("{x:.6}"));
                same(&format!("{:.3}", x * 1e3));
            }
        }
    }

    #[test]
    fn leading_digits_of_a_word() {
        let ld = |s: &[u8; 8]| leading_digits(u64::from_le_bytes(*s));
        assert_eq!(ld(b"12345678"), (8, 12_345_678));
        assert_eq!(ld(b"00000009"), (8, 9));
        assert_eq!(ld(b"99999999"), (8, 99_999_999));
        assert_eq!(ld(b"1234567/"), (7, 1_234_567));
        assert_eq!(ld(b"1234567:"), (7, 1_234_567));
        assert_eq!(ld(b"123 5678"), (3, 123));
        assert_eq!(ld(b"5,1.25,3"), (1, 5));
        assert_eq!(ld(b"0\x00999999"), (1, 0));
        assert_eq!(ld(b"\xb02345678"), (0, 0));
        assert_eq!(ld(b"1234567\xff"), (7, 1_234_567));
        assert_eq!(ld(b"98\xff\xff\xff\x00\x00\x00"), (2, 98));
        assert_eq!(ld(b",1234567"), (0, 0));
    }

    /// A digit string of random shape: 1-22 significant digits (17-20 often, what lossless
    /// f64 output and hand-typed data have), leading zeros, a point anywhere or none, an
    /// exponent of any size or none, subnormal and overflowing magnitudes included.
    fn random_number(s: &mut u64) -> String {
        let mut next = |m: u64| xorshift(s) % m;
        let mut t = String::new();
        match next(3) {
            0 => t.push('-'),
            1 if next(4) == 0 => t.push('+'),
            _ => {}
        }
        let n = [1, 3, 8, 9, 15, 16, 17, 17, 18, 19, 19, 20, 21, 22][next(14) as usize];
        let mut ds: Vec<u8> = (0..n).map(|_| b'0' + next(10) as u8).collect();
        if next(5) == 0 {
            ds.splice(0..0, std::iter::repeat_n(b'0', next(6) as usize + 1));
        }
        let dot = next(ds.len() as u64 + 2) as usize;
        for (k, &d) in ds.iter().enumerate() {
            if k == dot {
                t.push('.');
            }
            t.push(d as char);
        }
        if next(3) == 0 {
            t.push(if next(2) == 0 { 'e' } else { 'E' });
            let x = [0, 1, 5, 15, 22, 23, 30, 290, 308, 309, 320, 324, 330, 400][next(14) as usize];
            match next(3) {
                0 => t.push('-'),
                1 => t.push('+'),
                _ => {}
            }
            t.push_str(&(x + next(4)).to_string());
        }
        t
    }

    #[test]
    fn agrees_with_std_on_random_digit_strings_in_a_line() {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut fast = 0;
        for _ in 0..300_000 {
            let tok = random_number(&mut s);
            same(&tok);
            // Inside a line: the number is followed by a field separator and more fields,
            // so the eight-byte windows reach past it.
            for sep in [",", " ", "\t", "\r\n", ";7.25,x", " 1.2345678901234567 8"] {
                let line = format!("{tok}{sep}12345678");
                let want = tok.parse::<f64>().ok();
                match parse_prefix(line.as_bytes()) {
                    Some((v, end)) if end == tok.len() => {
                        assert_eq!(Some(v.to_bits()), want.map(f64::to_bits), "{line:?}");
                        fast += 1;
                    }
                    Some((_, end)) => panic!("{line:?}: ends at {end}, not {}", tok.len()),
                    // The fast path may decline; then std decides on the token alone.
                    None => {}
                }
            }
        }
        // The fast path is what is tested: it must take a good share of the cases.
        assert!(fast > 300_000, "{fast}");
    }

    #[test]
    fn agrees_with_std_on_shortest_f32_digits_in_a_line() {
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..200_000 {
            let v = f32::from_bits(xorshift(&mut s) as u32);
            if !v.is_finite() {
                continue;
            }
            for tok in [format!("{v}"), format!("{v:e}"), format!("{}", f64::from(v) * 0.7)] {
                let line = format!("{tok} 0.5 1.25 2.5 5");
                if let Some((x, end)) = parse_prefix(line.as_bytes()) {
                    assert_eq!(end, tok.len(), "{line:?}");
                    assert_eq!(x.to_bits(), tok.parse::<f64>().unwrap().to_bits(), "{line:?}");
                }
            }
        }
    }

    #[test]
    fn fixed_decimals_are_what_std_writes() {
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || xorshift(&mut s);
        let (mut out, mut fast) = (Vec::new(), 0u32);
        let mut check = |v: f64, p: u8| {
            out.clear();
            fast += u32::from(push_fixed_fast(&mut out, v, p));
            out.clear();
            push_fixed(&mut out, v, p);
            assert_eq!(std::str::from_utf8(&out).unwrap(), format!("{v:.*}", usize::from(p)));
        };
        // Ties and near-ties: k / 2^m are exact in binary, so k/2^m at m decimals is an
        // exact tie in decimal for odd k; their neighbours are one ulp off a tie.
        for k in 0..2000u64 {
            for m in 1..=8 {
                let t = k as f64 / f64::from(1u32 << m);
                for v in [t, -t, t.next_up(), t.next_down(), -t.next_up()] {
                    for p in 0..=9 {
                        check(v, p);
                    }
                }
            }
        }
        for v in [0.0, -0.0, 0.5, -0.5, 1.5, 2.5, 1e15, 4.5e15, 1e16, 1e22, 1e300, 5e-324] {
            for p in 0..=25 {
                check(v, p);
            }
        }
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, f64::MIN_POSITIVE] {
            check(v, 3);
        }
        // Random values of every magnitude, and coordinates: 1.2M cases.
        for i in 0..100_000 {
            let r = next();
            let m = (r >> 11) as f64 / (1u64 << 53) as f64;
            let coord = m * 10f64.powi(i % 12 - 4) * if r & 1 == 0 { 1.0 } else { -1.0 };
            let any = f64::from_bits(next());
            for p in [0, 1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 17] {
                check(coord, p);
                if i % 8 == 0 {
                    check(any, p);
                }
            }
        }
        // The fast path must do most of the work, or this tests only std against itself.
        assert!(fast > 1_000_000, "{fast}");
    }

    #[test]
    fn unit_shape_reads_as_the_general_path_reads_it() {
        // `[-]i.f` with 1 to 8 integer and 0 to 12 fraction digits, then what may follow a
        // number in a line.
        let mut s = 0x51_7cc1_b727_220au64;
        let mut unit = 0;
        for _ in 0..200_000 {
            let r = xorshift(&mut s);
            let mut t = String::new();
            if r & 1 == 0 {
                t.push('-');
            }
            for k in 0..1 + (r >> 60) % 8 {
                t.push(char::from(b'0' + (r >> (1 + 3 * k)) as u8 % 10));
            }
            t.push('.');
            for k in 0..(r >> 8) % 13 {
                t.push(char::from(b'0' + (r >> (12 + 4 * k)) as u8 % 10));
            }
            let after = [
                " 0.5 0.25 0.125 0.0625",
                ",7,8,9,10,11,12,13,14",
                "\r\n1 2 3 4 5 6 7 8 9",
                "e5 1 2 3 4 5 6 7 8 9",
            ];
            for a in after {
                let line = format!("{t}{a}");
                let want = parse_general(line.as_bytes());
                if let Some(got) = parse_unit(line.as_bytes()) {
                    unit += 1;
                    let want = want.expect(&line);
                    assert_eq!((got.0.to_bits(), got.1), (want.0.to_bits(), want.1), "{line:?}");
                    assert_eq!(got.0.to_bits(), t.parse::<f64>().unwrap().to_bits(), "{line:?}");
                }
            }
        }
        // Most of these lines have the shape; the test must exercise it.
        assert!(unit > 250_000, "{unit}");
    }

    #[test]
    fn prefix_stops_at_the_first_byte_after_the_number() {
        assert_eq!(parse_prefix(b"1.25 2"), Some((1.25, 4)));
        assert_eq!(parse_prefix(b"-3,4"), Some((-3.0, 2)));
        assert_eq!(parse_prefix(b"2e3\n"), Some((2000.0, 3)));
        assert_eq!(parse_prefix(b"x"), None);
        assert_eq!(parse_prefix(b"0.5684227,0.8180305\n"), Some((0.5684227, 9)));
        assert_eq!(parse_prefix(b"-0.026014637 0.11257821"), Some((-0.026014637, 12)));
        assert_eq!(parse_prefix(b"12345678.12345678e-3,1"), Some((12345.67812345678, 20)));
        assert!(parse_prefix(b"-0").unwrap().0.is_sign_negative());
    }
}
