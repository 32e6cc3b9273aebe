//! Element rows around seed nodes (the paper's "remove rows", Fig. 3 and 9): row 1 is every node
//! of an element touching a seed node, row k+1 every node of an element touching row ≤ k.

/// Row number of every node: 0 for seeds, r ≥ 1 for nodes first reached in row r, `u32::MAX`
/// for nodes not reached within `k` rows. Elements are node index lists.
pub fn node_rows<F: AsRef<[u32]>>(elements: &[F], node_count: usize, seeds: &[u32], k: u32) -> Vec<u32> {
    let mut off = vec![0usize; node_count + 1];
    for e in elements {
        for &n in e.as_ref() {
            if (n as usize) < node_count {
                off[n as usize + 1] += 1;
            }
        }
    }
    for i in 0..node_count {
        off[i + 1] += off[i];
    }
    let mut fill = off.clone();
    let mut inc = vec![0u32; off[node_count]];
    for (ei, e) in elements.iter().enumerate() {
        for &n in e.as_ref() {
            if (n as usize) < node_count {
                inc[fill[n as usize]] = ei as u32;
                fill[n as usize] += 1;
            }
        }
    }
    let mut row = vec![u32::MAX; node_count];
    let mut done_el = vec![false; elements.len()];
    let mut front: Vec<u32> = Vec::new();
    for &s in seeds {
        if (s as usize) < node_count && row[s as usize] != 0 {
            row[s as usize] = 0;
            front.push(s);
        }
    }
    for r in 1..=k {
        let mut next = Vec::new();
        for &n in &front {
            for &e in &inc[off[n as usize]..off[n as usize + 1]] {
                if std::mem::replace(&mut done_el[e as usize], true) {
                    continue;
                }
                for &m in elements[e as usize].as_ref() {
                    if (m as usize) < node_count && row[m as usize] == u32::MAX {
                        row[m as usize] = r;
                        next.push(m);
                    }
                }
            }
        }
        if next.is_empty() {
            break;
        }
        front = next;
    }
    row
}

/// Nodes within `k` element rows of the seeds, seeds included, sorted.
pub fn nodes_within_rows<F: AsRef<[u32]>>(elements: &[F], node_count: usize, seeds: &[u32], k: u32) -> Vec<u32> {
    node_rows(elements, node_count, seeds, k).iter().enumerate().filter(|(_, &r)| r != u32::MAX).map(|(i, _)| i as u32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 4×1 strip of quads: nodes 0..5 bottom, 5..10 top.
    fn strip() -> Vec<[u32; 4]> {
        (0..4).map(|i| [i, i + 1, i + 6, i + 5]).collect()
    }

    #[test]
    fn rows_along_a_strip() {
        let r = node_rows(&strip(), 10, &[0, 5], 2);
        assert_eq!(r, vec![0, 1, 2, u32::MAX, u32::MAX, 0, 1, 2, u32::MAX, u32::MAX]);
        assert_eq!(nodes_within_rows(&strip(), 10, &[0, 5], 1), vec![0, 1, 5, 6]);
        assert_eq!(nodes_within_rows(&strip(), 10, &[0], 0), vec![0]);
        // a seed at a diagonal corner still reaches the whole quad in row 1
        assert_eq!(nodes_within_rows(&strip(), 10, &[7], 1), vec![1, 2, 3, 6, 7, 8]);
    }
}
