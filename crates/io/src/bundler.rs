//! Bundler `bundle.out` (v0.3) files: the cameras (and points) a structure-from-motion run
//! registered, read as `sslf_model::pose::BundlerCamera`s for Eq. 3. Every count is checked
//! against the lines left before anything is sized by it.

use std::path::Path;

use glam::{Mat3, Vec3};
use sslf_model::pose::BundlerCamera;

use crate::{IoError, Limits};

/// Reads and parses the `bundle.out` file at `path` (at most [`Limits::max_text_bytes`]);
/// a parse error names the file and the line.
pub fn read_bundle_out(path: &Path, limits: &Limits) -> crate::Result<Bundle> {
    let data = crate::read_text_file(path, limits)?;
    let text = std::str::from_utf8(&data)
        .map_err(|_| IoError::invalid(path, "a bundle.out file is text (UTF-8)"))?;
    parse_bundle_out(text).map_err(|e| IoError::invalid(path, e.to_string()))
}

/// One 3-D point of a Bundler file.
#[derive(Clone, Debug, PartialEq)]
pub struct BundlerPoint {
    /// World position.
    pub position: Vec3,
    /// RGB colour, 0–255.
    pub color: [u8; 3],
    /// (camera index, key index, x, y) of each view of the point.
    pub views: Vec<(u32, u32, f32, f32)>,
}

/// The contents of a Bundler `bundle.out` (v0.3) file.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Bundle {
    /// Cameras in file order (unregistered ones included, see [`BundlerCamera::is_registered`]).
    pub cameras: Vec<BundlerCamera>,
    /// 3-D points in file order.
    pub points: Vec<BundlerPoint>,
}

/// A line-oriented reader of whitespace-separated numbers that remembers line numbers and
/// how many data lines are left (so a count read from the file can be checked against what
/// the rest of the text can hold before anything is allocated for it).
struct Lines<'a> {
    lines: std::iter::Peekable<std::iter::Enumerate<std::str::Lines<'a>>>,
    last: usize,
    /// Data lines (neither blank nor a `#` comment) not yet read.
    left: usize,
}

/// Whether a line holds data (is neither blank nor a `#` comment).
fn is_data(line: &str) -> bool {
    let t = line.trim();
    !t.is_empty() && !t.starts_with('#')
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        Lines {
            lines: text.lines().enumerate().peekable(),
            last: 0,
            left: text.lines().filter(|l| is_data(l)).count(),
        }
    }

    /// The next line that is not blank and not a `#` comment, with its 1-based number.
    fn next_data(&mut self, what: &str) -> Result<(usize, &'a str), IoError> {
        for (i, line) in self.lines.by_ref() {
            self.last = i + 1;
            if is_data(line) {
                self.left -= 1;
                return Ok((i + 1, line.trim()));
            }
        }
        Err(IoError::Bundler {
            line: self.last + 1,
            reason: format!("unexpected end of file, expected {what}"),
        })
    }

    /// Parses the next data line as exactly `n` numbers of type `T`.
    fn numbers<T: std::str::FromStr>(
        &mut self,
        n: usize,
        what: &str,
    ) -> Result<(usize, Vec<T>), IoError> {
        let (line, text) = self.next_data(what)?;
        let v = parse_all::<T>(text, line, what)?;
        if v.len() != n {
            return Err(IoError::Bundler {
                line,
                reason: format!("expected {n} numbers ({what}), found {}", v.len()),
            });
        }
        Ok((line, v))
    }
}

fn parse_all<T: std::str::FromStr>(text: &str, line: usize, what: &str) -> Result<Vec<T>, IoError> {
    text.split_whitespace()
        .map(|tok| {
            tok.parse::<T>().map_err(|_| IoError::Bundler {
                line,
                reason: format!("{what}: cannot parse {tok:?} as a number"),
            })
        })
        .collect()
}

fn finite3(v: &[f32], line: usize, what: &str) -> Result<Vec3, IoError> {
    let p = Vec3::new(v[0], v[1], v[2]);
    if p.is_finite() {
        Ok(p)
    } else {
        Err(IoError::Bundler {
            line,
            reason: format!("{what} is not finite"),
        })
    }
}

/// Parses the text of a Bundler `bundle.out` v0.3 file (no file I/O: pass the contents).
///
/// Layout: an optional `# Bundle file v0.3` header, `<num_cameras> <num_points>`, then per
/// camera `f k1 k2`, three rows of `R` and `t`, then per point its position, colour and view
/// list `n  cam key x y …`. Blank lines and `#` comments are skipped. Errors name the 1-based
/// line. A header naming another version is rejected.
///
/// Every count is checked against what the text can hold before anything is allocated for
/// it: the camera and point counts against the data lines left (5 a camera, 3 a point), a
/// view count against the numbers on its line (4 a view); an error names the count.
pub fn parse_bundle_out(text: &str) -> Result<Bundle, IoError> {
    if let Some(first) = text.lines().next() {
        let f = first.trim();
        if f.starts_with('#')
            && f.to_ascii_lowercase().contains("bundle file")
            && !f.contains("v0.3")
        {
            return Err(IoError::Bundler {
                line: 1,
                reason: format!("unsupported version header {f:?} (expected v0.3)"),
            });
        }
    }
    let mut r = Lines::new(text);
    let (line, counts) = r.numbers::<u64>(2, "<num_cameras> <num_points>")?;
    // Each camera takes 5 data lines and each point 3: counts the rest of the text cannot
    // hold are refused here, before anything is allocated for them.
    let (nc, np) = (counts[0], counts[1]);
    let (need_c, need_p) = (nc.saturating_mul(5), np.saturating_mul(3));
    let left = r.left as u64;
    if need_c.saturating_add(need_p) > left {
        let field = if need_c > left {
            "num_cameras"
        } else if need_p > left {
            "num_points"
        } else {
            "num_cameras + num_points"
        };
        return Err(IoError::Bundler {
            line,
            reason: format!(
                "{field}: {nc} cameras and {np} points need {} more lines (5 a camera, 3 a \
                 point), the file has {left}",
                need_c.saturating_add(need_p)
            ),
        });
    }
    // Both within the data lines, so within usize.
    let (nc, np) = (nc as usize, np as usize);
    let mut cameras = Vec::with_capacity(nc);
    for c in 0..nc {
        let (line, fk) = r.numbers::<f32>(3, &format!("camera {c}: f k1 k2"))?;
        if !fk.iter().all(|v| v.is_finite()) {
            return Err(IoError::Bundler {
                line,
                reason: format!("camera {c}: f k1 k2 not finite"),
            });
        }
        let mut rows = [Vec3::ZERO; 3];
        for (k, row) in rows.iter_mut().enumerate() {
            let (line, v) = r.numbers::<f32>(3, &format!("camera {c}: rotation row {k}"))?;
            *row = finite3(&v, line, "rotation row")?;
        }
        let (line, v) = r.numbers::<f32>(3, &format!("camera {c}: translation"))?;
        let t = finite3(&v, line, "translation")?;
        let rotation = Mat3::from_cols(rows[0], rows[1], rows[2]).transpose();
        let cam = BundlerCamera {
            focal: fk[0],
            radial: [fk[1], fk[2]],
            rotation,
            translation: t,
        };
        if cam.is_registered() {
            let e = rotation.transpose() * rotation - Mat3::IDENTITY;
            let err = e.to_cols_array().iter().fold(0.0f32, |m, v| m.max(v.abs()));
            if err > 1e-3 || rotation.determinant() <= 0.0 {
                return Err(IoError::Bundler {
                    line: line.saturating_sub(3),
                    reason: format!("camera {c}: R is not a rotation (|RᵀR − I|∞ = {err:e})"),
                });
            }
        }
        cameras.push(cam);
    }
    let mut points = Vec::with_capacity(np);
    for p in 0..np {
        let (line, v) = r.numbers::<f32>(3, &format!("point {p}: position"))?;
        let position = finite3(&v, line, "point position")?;
        let (_, c) = r.numbers::<u8>(3, &format!("point {p}: colour"))?;
        let (line, vl) = r.next_data(&format!("point {p}: view list"))?;
        let toks: Vec<&str> = vl.split_whitespace().collect();
        let n: usize =
            toks.first()
                .and_then(|t| t.parse().ok())
                .ok_or_else(|| IoError::Bundler {
                    line,
                    reason: format!("point {p}: view list must start with the view count"),
                })?;
        // 4 numbers a view after the count: a count the line cannot hold is refused before
        // anything is allocated for it (and before `1 + 4·n` could overflow).
        let after = toks.len() - 1;
        if n > after / 4 || after != 4 * n {
            return Err(IoError::Bundler {
                line,
                reason: format!(
                    "point {p}: view count {n}: the line has {after} numbers after it, 4 a view"
                ),
            });
        }
        let mut views = Vec::with_capacity(n);
        for k in 0..n {
            let bad = |tok: &str| IoError::Bundler {
                line,
                reason: format!("point {p}: view {k}: cannot parse {tok:?}"),
            };
            let t = &toks[1 + 4 * k..5 + 4 * k];
            let cam: u32 = t[0].parse().map_err(|_| bad(t[0]))?;
            let key: u32 = t[1].parse().map_err(|_| bad(t[1]))?;
            let x: f32 = t[2].parse().map_err(|_| bad(t[2]))?;
            let y: f32 = t[3].parse().map_err(|_| bad(t[3]))?;
            if cam as usize >= nc {
                return Err(IoError::Bundler {
                    line,
                    reason: format!("point {p}: view {k} names camera {cam} of {nc}"),
                });
            }
            views.push((cam, key, x, y));
        }
        points.push(BundlerPoint {
            position,
            color: [c[0], c[1], c[2]],
            views,
        });
    }
    if let Ok((line, _)) = r.next_data("") {
        return Err(IoError::Bundler {
            line,
            reason: "unexpected data after the last point".into(),
        });
    }
    Ok(Bundle { cameras, points })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const BUNDLE: &str = "# Bundle file v0.3
3 2
500 -0.1 0.01
1 0 0
0 1 0
0 0 1
0 0 -2
0 0 0
0 0 0
0 0 0
0 0 0
0 0 0
600 0 0
0 -1 0
1 0 0
0 0 1
1 2 3
0.5 0.25 -1
255 128 0
2 0 7 10.5 -3.25 2 9 1 2
1 1 1
10 20 30
0
";

    #[test]
    fn bundler_parse_and_conventions() {
        let b = parse_bundle_out(BUNDLE).unwrap();
        assert_eq!(b.cameras.len(), 3);
        assert_eq!(b.points.len(), 2);
        let c0 = b.cameras[0];
        assert_eq!(c0.focal, 500.0);
        assert_eq!(c0.radial, [-0.1, 0.01]);
        // R = I, t = (0, 0, −2): centre = −Rᵀt = (0, 0, 2).
        assert_eq!(c0.center(), Vec3::new(0.0, 0.0, 2.0));
        // Looking down −Z: probe forward (+X) is world −Z for R = I.
        let pose = c0.probe_pose();
        assert!((pose.dir_to_world(Vec3::X) - -Vec3::Z).length() < 1e-6);
        assert!((pose.dir_to_world(Vec3::Z) - Vec3::Y).length() < 1e-6);
        pose.validate().unwrap();
        assert!(!b.cameras[1].is_registered());
        // Camera 2: rows of R are (0,−1,0), (1,0,0), (0,0,1): R·X = (0, 1, 0).
        let c2 = b.cameras[2];
        assert_eq!(c2.rotation * Vec3::X, Vec3::Y);
        assert!((c2.camera_to_world().transform_point(Vec3::ZERO) - c2.center()).length() < 1e-6);
        assert!((c2.rotation * c2.center() + c2.translation).length() < 1e-6);
        assert_eq!(b.points[0].color, [255, 128, 0]);
        assert_eq!(
            b.points[0].views,
            vec![(0, 7, 10.5, -3.25), (2, 9, 1.0, 2.0)]
        );
        assert!(b.points[1].views.is_empty());
    }

    #[test]
    fn bundler_errors_name_lines() {
        let bad = BUNDLE.replace("0 0 -2", "0 zero -2");
        let e = parse_bundle_out(&bad).unwrap_err();
        assert!(matches!(e, IoError::Bundler { line: 7, .. }), "{e}");
        let truncated: String = BUNDLE.lines().take(9).collect::<Vec<_>>().join("\n");
        let e = parse_bundle_out(&truncated).unwrap_err();
        assert!(matches!(e, IoError::Bundler { .. }), "{e}");
        let bad = BUNDLE.replace("2 0 7 10.5 -3.25 2 9 1 2", "2 0 7 10.5 -3.25");
        assert!(matches!(
            parse_bundle_out(&bad),
            Err(IoError::Bundler { line: 20, .. })
        ));
        let bad = BUNDLE.replace("2 0 7 10.5 -3.25 2 9 1 2", "1 5 7 10.5 -3.25");
        assert!(parse_bundle_out(&bad).is_err(), "camera index out of range");
        let bad = BUNDLE.replace("0 -1 0\n1 0 0", "0 -2 0\n1 0 0");
        assert!(matches!(
            parse_bundle_out(&bad),
            Err(IoError::Bundler { line: 14, .. })
        ));
        assert!(parse_bundle_out("# Bundle file v0.2\n0 0\n").is_err());
        assert!(parse_bundle_out("").is_err());
        assert_eq!(parse_bundle_out("0 0\n").unwrap(), Bundle::default());
        assert!(parse_bundle_out("0 0\n1 2 3\n").is_err());
    }

    /// A header claiming more cameras or points than the rest of the text can hold is an
    /// error naming the count, at the header line, before anything is allocated for them (the
    /// old parser reserved up to 64 Ki cameras and 1 Mi points first, then ran out of lines).
    #[test]
    fn bundler_counts_beyond_the_text_are_refused_at_the_header() {
        let pad = |head: &str| {
            let mut t = format!("# Bundle file v0.3\n{head}\n");
            while t.len() < 100 {
                t.push_str("# padding\n");
            }
            t
        };
        for (head, field) in [
            ("4294967295 0", "num_cameras: 4294967295 cameras"),
            (
                "0 4294967295",
                "num_points: 0 cameras and 4294967295 points",
            ),
            ("18446744073709551615 18446744073709551615", "num_cameras"),
        ] {
            let text = pad(head);
            assert!(text.len() <= 110);
            match parse_bundle_out(&text) {
                Err(IoError::Bundler { line: 2, reason }) => {
                    assert!(reason.starts_with(field), "{head}: {reason}");
                    assert!(reason.contains("the file has 0"), "{head}: {reason}");
                }
                other => panic!("{head}: expected an error at line 2, got {other:?}"),
            }
        }
        // One camera and one point need 8 lines; 7 are there.
        let short: String = BUNDLE
            .replace("3 2", "1 1")
            .lines()
            .take(9)
            .collect::<Vec<_>>()
            .join("\n");
        let e = parse_bundle_out(&short).unwrap_err().to_string();
        assert!(
            e.starts_with("bundle.out line 2: num_cameras + num_points"),
            "{e}"
        );
    }

    /// A view count whose `1 + 4·n` overflows is an error naming the point and the count (the
    /// old parser overflowed, and in a release build then asked `Vec::with_capacity` for
    /// 2^62 views).
    #[test]
    fn bundler_view_count_beyond_the_line_is_refused() {
        for n in ["4611686018427387904", "18446744073709551615", "3"] {
            let text = format!("0 1\n1 2 3\n255 0 0\n{n} 0 0 1.5 2.5\n");
            match parse_bundle_out(&text) {
                Err(IoError::Bundler { line: 4, reason }) => assert_eq!(
                    reason,
                    format!("point 0: view count {n}: the line has 4 numbers after it, 4 a view")
                ),
                other => panic!("{n}: expected an error at line 4, got {other:?}"),
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]
        /// Arbitrary text never panics the Bundler parser.
        #[test]
        fn prop_bundler_never_panics(text in "\\PC{0,200}") {
            let _ = parse_bundle_out(&text);
        }

        /// Corrupting one token of a valid file gives an error or a parse, never a panic, and
        /// errors carry a line number inside the file.
        #[test]
        fn prop_bundler_corrupted_token(k in 0usize..80, junk in "[-a-z0-9.eE+]{0,6}") {
            let mut toks: Vec<String> = BUNDLE.split(' ').map(str::to_string).collect();
            let i = k % toks.len();
            toks[i] = junk;
            let text = toks.join(" ");
            if let Err(IoError::Bundler { line, .. }) = parse_bundle_out(&text) {
                prop_assert!(line >= 1 && line <= text.lines().count() + 1);
            }
        }
    }
}
