//! Grouping final postures into distinct ones (docs/model.md §5, Exp 2).

/// A group of postures that are all the same posture.
#[derive(Debug, Clone, PartialEq)]
pub struct PostureGroup {
    /// The first member's joint angles (rad).
    pub representative: Vec<f64>,
    /// Indices of the members in the input, ascending.
    pub members: Vec<usize>,
}

/// Groups postures (joint angles, rad): two postures are the same when every
/// joint differs by less than `tol` (rad; docs/model.md §5 uses 1°). Groups are
/// formed greedily in input order against each group's first member, so the
/// result is deterministic; they are returned largest first (ties by first
/// member).
pub fn distinct_postures(postures: &[Vec<f64>], tol: f64) -> Vec<PostureGroup> {
    let mut groups: Vec<PostureGroup> = Vec::new();
    for (i, p) in postures.iter().enumerate() {
        let same = |g: &&mut PostureGroup| {
            g.representative.len() == p.len()
                && g.representative
                    .iter()
                    .zip(p)
                    .all(|(a, b)| (a - b).abs() < tol)
        };
        match groups.iter_mut().find(|g| same(g)) {
            Some(g) => g.members.push(i),
            None => groups.push(PostureGroup {
                representative: p.clone(),
                members: vec![i],
            }),
        }
    }
    groups.sort_by(|a, b| {
        b.members
            .len()
            .cmp(&a.members.len())
            .then(a.members[0].cmp(&b.members[0]))
    });
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn postures_within_tolerance_on_every_joint_are_one() {
        let t = 1f64.to_radians();
        let finals = vec![
            vec![0.0, 0.0],
            vec![0.5 * t, -0.5 * t],
            vec![0.5 * t, 1.5 * t],
            vec![0.0, 1.4 * t],
        ];
        let g = distinct_postures(&finals, t);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].members, vec![0, 1]);
        assert_eq!(g[1].members, vec![2, 3]);
    }

    #[test]
    fn no_postures_no_groups() {
        assert!(distinct_postures(&[], 0.1).is_empty());
    }
}
