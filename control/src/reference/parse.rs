//! Waypoint text: `"x1,y1; x2,y2; ..."`.

/// Parses waypoint text into pairs (see [`WaypointPath::parse`](super::WaypointPath::parse)).
pub fn parse_points(text: &str) -> Result<Vec<(f64, f64)>, String> {
    let mut out = Vec::new();
    for raw in text.split([';', '\n']) {
        let pair = raw.trim();
        if pair.is_empty() {
            continue;
        }
        let k = out.len() + 1;
        let tokens: Vec<&str> = if pair.contains(',') {
            pair.split(',').map(str::trim).collect()
        } else {
            pair.split_whitespace().collect()
        };
        if tokens.len() != 2 {
            return Err(format!(
                "waypoint pair {k} ('{pair}'): expected 2 coordinates 'x,y' or 'x y', found {}",
                tokens.len()
            ));
        }
        let mut xy = [0.0; 2];
        for (c, (tok, name)) in tokens.iter().zip(["x", "y"]).enumerate() {
            if tok.is_empty() {
                return Err(format!("waypoint pair {k} ('{pair}'): the {name} coordinate is empty"));
            }
            let val: f64 = tok.parse().map_err(|_| {
                format!("waypoint pair {k} ('{pair}'): cannot parse the {name} coordinate '{tok}' as a number")
            })?;
            if !val.is_finite() {
                return Err(format!("waypoint pair {k} ('{pair}'): the {name} coordinate '{tok}' is not finite"));
            }
            xy[c] = val;
        }
        out.push((xy[0], xy[1]));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{WaypointPath, WaypointPathSpec};

    #[test]
    fn reference_parse_round_trip_and_formats() {
        let pts = vec![(0.0, 0.0), (1.25, -3.5), (7.0 / 3.0, 1e-3), (42.0, 0.1 + 0.2), (5e10, -1e-10)];
        let text = pts.iter().map(|(x, y)| format!("{x},{y}")).collect::<Vec<_>>().join("; ");
        let p = WaypointPath::parse(&text, 2.0, 1.0, 0.1).unwrap();
        assert_eq!(p.points(), &pts[..]);
        assert_eq!(p, WaypointPath::new(&pts, 2.0, 1.0, 0.1).unwrap());
        let cases: [(&str, &[(f64, f64)]); 6] = [
            ("0,0;1,1", &[(0.0, 0.0), (1.0, 1.0)]),
            ("  0 , 0 ;  1 ,  1  ;", &[(0.0, 0.0), (1.0, 1.0)]),
            ("0 0\n1 1\n\n  2\t3  \n", &[(0.0, 0.0), (1.0, 1.0), (2.0, 3.0)]),
            ("0,0\r\n1.5e1, -2\r\n", &[(0.0, 0.0), (15.0, -2.0)]),
            (";;0 0;\n;1 1;;\n", &[(0.0, 0.0), (1.0, 1.0)]),
            ("-1,+2\n3 4; 5,6", &[(-1.0, 2.0), (3.0, 4.0), (5.0, 6.0)]),
        ];
        for (text, want) in cases {
            assert_eq!(parse_points(text).unwrap(), want, "{text:?}");
            assert_eq!(WaypointPath::parse(text, 1.0, 1.0, 1.0).unwrap().points(), want);
        }
        // Serde form is the spec; rebuilding from it gives an equal path.
        let spec: WaypointPathSpec = p.clone().into();
        assert_eq!(WaypointPath::try_from(spec).unwrap(), p);
        let bad = WaypointPathSpec { points: vec![(0.0, 0.0)], cruise_speed: 1.0, accel: 1.0, turn_radius: 1.0 };
        assert!(WaypointPath::try_from(bad).is_err());
    }

    #[test]
    fn reference_parse_errors() {
        let cases = [
            ("0,0; a,1", "pair 2", "'a'"),
            ("0,0; 1,b", "pair 2", "y coordinate 'b'"),
            ("0,0; 1", "pair 2", "found 1"),
            ("0,0,0; 1,1", "pair 1", "found 3"),
            ("0 0 0\n1 1", "pair 1", "found 3"),
            ("0,0; ,1", "pair 2", "x coordinate is empty"),
            ("0,0\n1,", "pair 2", "y coordinate is empty"),
            ("0,0; 1;2", "pair 2", "found 1"),
            ("0,0; inf,1", "pair 2", "not finite"),
            ("0,0; 1,NaN", "pair 2", "not finite"),
            ("0,0; 1,2; 3x,4", "pair 3", "'3x'"),
            ("", "at least 2 points", ""),
            ("  \n ; \n", "at least 2 points", ""),
            ("3,4", "at least 2 points", ""),
            ("1,1; 1,1", "waypoints 1", "apart"),
        ];
        for (text, m1, m2) in cases {
            match WaypointPath::parse(text, 1.0, 1.0, 1.0) {
                Ok(_) => panic!("{text:?} accepted"),
                Err(e) => assert!(e.contains(m1) && e.contains(m2), "{text:?}: '{e}' lacks '{m1}'/'{m2}'"),
            }
        }
        assert!(WaypointPath::parse("0,0;1,1", 0.0, 1.0, 1.0).unwrap_err().contains("cruise_speed"));
    }
}
