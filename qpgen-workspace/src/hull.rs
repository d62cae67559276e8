//! Incremental convex hull in 2 and 3 dimensions, for points with small integer coordinates.
//!
//! The boundary is kept as simplicial facets (segments in 2D, triangles in 3D) with outward
//! normals and neighbour links. Inserting a point outside removes the facets it sees and joins
//! it to the horizon. Every predicate is `normal . q - offset` with the normal a cross product
//! of coordinate differences; for integer coordinates below [`MAX_COORD`] in magnitude every
//! such value is an integer below `2^53`, so the arithmetic is exact and the hull is correct
//! also for the many coplanar and collinear points of a grid (a point on a facet's plane does
//! not see it; coplanar triangles may remain, which is harmless).
//!
//! Points that are not extreme (inside a face or an edge, as grid points often are once the
//! hull has grown past them) can be removed with [`Hull::simplify`], so the facets stay few.

/// Largest coordinate magnitude for which the predicates are exact (`6 (2 MAX_COORD)^3` and
/// the products in the normals stay below `2^53`).
pub const MAX_COORD: f64 = 32_768.0;

/// One simplicial facet of the boundary.
#[derive(Clone, Debug)]
pub struct Facet<const N: usize> {
    /// Vertex ids, oriented so that `normal` points out.
    pub v: [u32; N],
    /// `nbr[k]`: the facet across the ridge opposite `v[k]`.
    pub nbr: [u32; N],
    /// Outward normal (not normalised; integer-valued for integer input).
    pub normal: [f64; N],
    /// `normal . v[0]`.
    pub offset: f64,
    /// The plane exactly: the normal divided by the gcd of its entries, and the offset so
    /// divided (equal keys: the same plane).
    pub key: ([i64; N], i64),
    /// Whether the facet is on the current boundary.
    pub alive: bool,
}

/// What [`Hull::insert`] changed.
#[derive(Clone, Debug, Default)]
pub struct Insertion {
    /// The new facets (all contain the new vertex).
    pub new_facets: Vec<u32>,
    /// The vertices on the horizon (each in some new facet), for [`Hull::simplify`].
    pub horizon: Vec<u32>,
}

/// What [`Hull::simplify`] changed.
#[derive(Clone, Debug, Default)]
pub struct Simplified {
    /// The facets that replace the removed vertex's star.
    pub new_facets: Vec<u32>,
}

/// A full-dimensional convex hull in `N = 2` or `N = 3` dimensions.
#[derive(Clone, Debug)]
pub struct Hull<const N: usize> {
    pts: Vec<[f64; N]>,
    facets: Vec<Facet<N>>,
    free: Vec<u32>,
    alive: usize,
    /// `(N + 1)` times the centroid of the first simplex: strictly inside for ever.
    inner_sum: [f64; N],
    mark: Vec<u32>,
    epoch: u32,
}

impl<const N: usize> Hull<N> {
    /// The hull of `N + 1` affinely independent points. Returns `None` when they are not
    /// (or `N` is not 2 or 3).
    #[must_use]
    pub fn from_simplex(simplex: &[[f64; N]]) -> Option<Self> {
        if !(N == 2 || N == 3) || simplex.len() != N + 1 {
            return None;
        }
        let mut inner_sum = [0.0; N];
        for p in simplex {
            for k in 0..N {
                inner_sum[k] += p[k];
            }
        }
        let mut hull = Hull {
            pts: simplex.to_vec(),
            facets: Vec::new(),
            free: Vec::new(),
            alive: 0,
            inner_sum,
            mark: Vec::new(),
            epoch: 0,
        };
        // Facet i omits vertex i.
        for i in 0..=N {
            let mut v = [0_u32; N];
            let mut s = 0;
            for j in 0..=N {
                if j != i {
                    v[s] = u32::try_from(j).unwrap_or(0);
                    s += 1;
                }
            }
            let f = hull.make_facet(v)?;
            hull.facets.push(f);
        }
        // The facet across the ridge opposite v[k] omits v[k]: it has index v[k].
        for f in &mut hull.facets {
            f.nbr = f.v;
        }
        hull.alive = N + 1;
        Some(hull)
    }

    /// A facet through `v`, oriented outward; `None` if degenerate.
    #[allow(clippy::cast_precision_loss)]
    fn make_facet(&self, mut v: [u32; N]) -> Option<Facet<N>> {
        let mut normal = plane_normal::<N>(&v.map(|i| self.pts[i as usize]));
        if normal.iter().all(|&c| c == 0.0) {
            return None;
        }
        let p0 = self.pts[v[0] as usize];
        let mut offset = dot(&normal, &p0);
        // Orientation: the inner point (sum / (N + 1)) must be strictly below.
        let s = dot(&normal, &self.inner_sum) - offset * (N as f64 + 1.0);
        if s > 0.0 {
            v.swap(0, 1);
            for c in &mut normal {
                *c = -*c;
            }
            offset = -offset;
        } else if s == 0.0 {
            return None;
        }
        Some(Facet {
            v,
            nbr: [u32::MAX; N],
            normal,
            offset,
            key: plane_key(&normal, offset),
            alive: true,
        })
    }

    /// Vertex coordinates by id (every inserted point; some may no longer be vertices).
    #[must_use]
    pub fn points(&self) -> &[[f64; N]] {
        &self.pts
    }

    /// The facet with this id (alive or not).
    #[must_use]
    pub fn facet(&self, f: u32) -> &Facet<N> {
        &self.facets[f as usize]
    }

    /// Ids of the facets on the boundary, in increasing order.
    pub fn alive_facets(&self) -> impl Iterator<Item = u32> + '_ {
        self.facets
            .iter()
            .enumerate()
            .filter(|(_, f)| f.alive)
            .map(|(i, _)| u32::try_from(i).unwrap_or(u32::MAX))
    }

    /// Number of boundary facets.
    #[must_use]
    pub fn num_facets(&self) -> usize {
        self.alive
    }

    /// `normal . q - offset` for facet `f`: positive exactly when `q` sees `f`.
    #[must_use]
    pub fn side(&self, f: u32, q: &[f64; N]) -> f64 {
        let f = &self.facets[f as usize];
        dot(&f.normal, q) - f.offset
    }

    /// A boundary facet that `q` sees, by scanning them all; `None` when `q` is in the hull.
    #[must_use]
    pub fn find_visible(&self, q: &[f64; N]) -> Option<u32> {
        self.alive_facets().find(|&f| self.side(f, q) > 0.0)
    }

    /// All facets `q` sees, found by a walk from `seed` (which `q` must see), in walk order.
    pub fn visible_from(&mut self, seed: u32, q: &[f64; N]) -> Vec<u32> {
        self.next_epoch();
        let mut out = vec![seed];
        self.mark[seed as usize] = self.epoch;
        let mut i = 0;
        while i < out.len() {
            let f = out[i];
            i += 1;
            for k in 0..N {
                let g = self.facets[f as usize].nbr[k];
                if self.mark[g as usize] != self.epoch && self.side(g, q) > 0.0 {
                    self.mark[g as usize] = self.epoch;
                    out.push(g);
                }
            }
        }
        out
    }

    fn next_epoch(&mut self) {
        if self.mark.len() < self.facets.len() {
            self.mark.resize(self.facets.len(), 0);
        }
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.mark.iter_mut().for_each(|m| *m = 0);
            self.epoch = 1;
        }
    }

    /// Adds `q`, which sees exactly the facets `visible` (from [`Hull::visible_from`] with the
    /// same `q`, no insertion in between). Returns `None`, changing nothing, when the input
    /// is inconsistent (a degenerate new facet: cannot happen for exact input).
    pub fn insert(&mut self, q: [f64; N], visible: &[u32]) -> Option<Insertion> {
        // Mark the visible set (again: the caller may have walked other points since).
        self.next_epoch();
        for &f in visible {
            self.mark[f as usize] = self.epoch;
        }
        let qid = u32::try_from(self.pts.len()).ok()?;
        self.pts.push(q);
        // Horizon ridges: (visible facet, slot of the dropped vertex, outside neighbour).
        let mut made: Vec<(Facet<N>, u32)> = Vec::new();
        for &f in visible {
            let fac = &self.facets[f as usize];
            for k in 0..N {
                let g = fac.nbr[k];
                if self.mark[g as usize] == self.epoch {
                    continue;
                }
                let mut v = fac.v;
                v[k] = qid;
                let Some(nf) = self.make_facet(v) else {
                    self.pts.pop();
                    return None;
                };
                made.push((nf, g));
            }
        }
        // Ids for the new facets.
        let mut ids = Vec::with_capacity(made.len());
        for _ in 0..made.len() {
            ids.push(self.alloc()?);
        }
        // Links: across the horizon ridge to the outside neighbour; across ridges through q
        // to the other new facet on them (keyed by the ridge's vertices other than q).
        let mut by_ridge: std::collections::HashMap<[u32; N], (u32, usize)> =
            std::collections::HashMap::with_capacity(2 * made.len());
        for (j, (mut nf, g)) in made.into_iter().enumerate() {
            let id = ids[j];
            let qslot = nf.v.iter().position(|&x| x == qid).unwrap_or(0);
            nf.nbr[qslot] = g;
            // In g, the slot that pointed into the visible set on this ridge.
            let gf = &mut self.facets[g as usize];
            for s in 0..N {
                let h = gf.nbr[s];
                if self.mark.get(h as usize) == Some(&self.epoch) {
                    // The ridge of g opposite v[s] must be the ridge of nf opposite q.
                    let ridge_ok = (0..N).filter(|&t| t != s).all(|t| nf.v.contains(&gf.v[t]));
                    if ridge_ok {
                        gf.nbr[s] = id;
                        break;
                    }
                }
            }
            for s in 0..N {
                if s == qslot {
                    continue;
                }
                let mut key = [u32::MAX; N];
                let mut t = 0;
                for (r, &x) in nf.v.iter().enumerate() {
                    if r != s && x != qid {
                        key[t] = x;
                        t += 1;
                    }
                }
                key[..t].sort_unstable();
                match by_ridge.remove(&key) {
                    Some((other, oslot)) => {
                        nf.nbr[s] = other;
                        self.facets[other as usize].nbr[oslot] = id;
                    }
                    None => {
                        by_ridge.insert(key, (id, s));
                    }
                }
            }
            self.facets[id as usize] = nf;
        }
        for &f in visible {
            self.facets[f as usize].alive = false;
            self.free.push(f);
        }
        self.alive = self.alive + ids.len() - visible.len();
        let mut horizon: Vec<u32> = ids
            .iter()
            .flat_map(|&f| self.facets[f as usize].v)
            .filter(|&x| x != qid)
            .collect();
        horizon.sort_unstable();
        horizon.dedup();
        Some(Insertion {
            new_facets: ids,
            horizon,
        })
    }

    /// A fresh facet id (recycled or new).
    fn alloc(&mut self) -> Option<u32> {
        if let Some(id) = self.free.pop() {
            return Some(id);
        }
        let id = u32::try_from(self.facets.len()).ok()?;
        self.facets.push(Facet {
            v: [0; N],
            nbr: [u32::MAX; N],
            normal: [0.0; N],
            offset: 0.0,
            key: ([0; N], 0),
            alive: false,
        });
        if self.mark.len() < self.facets.len() {
            self.mark.resize(self.facets.len(), 0);
        }
        Some(id)
    }

    /// A facet containing vertex `w`, found by a scan (tests and fallbacks).
    #[must_use]
    pub fn facet_with(&self, w: u32) -> Option<u32> {
        self.alive_facets()
            .find(|&f| self.facets[f as usize].v.contains(&w))
    }

    /// Removes vertex `w` if it is not extreme (it lies inside a face, or inside an edge, of
    /// the hull), re-triangulating its neighbourhood in the same planes; `start` is a facet
    /// containing `w`. The region covered and every plane stay the same.
    ///
    /// Returns the new facets, or `None` (nothing changed) when `w` is a true vertex or its
    /// neighbourhood could not be re-triangulated.
    #[allow(clippy::many_single_char_names, clippy::too_many_lines)]
    pub fn simplify(&mut self, w: u32, start: u32) -> Option<Simplified> {
        if N == 2 {
            return self.simplify_2d(w, start);
        }
        if N != 3 {
            return None;
        }
        // The star of w, counter-clockwise seen from outside: tris[i] = (w, link[i], link[i+1]).
        let mut tris: Vec<u32> = Vec::new();
        let mut link: Vec<u32> = Vec::new();
        let mut t = start;
        loop {
            let f = &self.facets[t as usize];
            if !f.alive || tris.len() > 4096 {
                return None;
            }
            let i = f.v.iter().position(|&x| x == w)?;
            link.push(f.v[(i + 1) % 3]);
            tris.push(t);
            t = f.nbr[(i + 1) % 3];
            if t == start {
                break;
            }
        }
        let k = tris.len();
        // Groups of consecutive coplanar triangles.
        let key = |t: u32| self.facets[t as usize].key;
        let boundaries: Vec<usize> = (0..k)
            .filter(|&i| key(tris[i]) != key(tris[(i + k - 1) % k]))
            .collect();
        let mut polygons: Vec<(Vec<u32>, Vec<u32>)> = Vec::new(); // (polygon, old tris)
        match boundaries.len() {
            0 => polygons.push((link.clone(), tris.clone())),
            2 => {
                for g in 0..2 {
                    let (a, b) = (boundaries[g], boundaries[(g + 1) % 2]);
                    let mut poly = Vec::new();
                    let mut old = Vec::new();
                    let mut i = a;
                    while i != b {
                        poly.push(link[i]);
                        old.push(tris[i]);
                        i = (i + 1) % k;
                    }
                    poly.push(link[b]);
                    polygons.push((poly, old));
                }
            }
            _ => return None,
        }
        // Triangulate every polygon (in the plane of its triangles) before changing anything.
        let mut new_tris: Vec<(Vec<[u32; 3]>, Vec<u32>)> = Vec::new();
        for (poly, old) in &polygons {
            let normal = self.facets[old[0] as usize].normal;
            let tri = ear_clip(&self.pts, poly, &normal)?;
            new_tris.push((tri, old.clone()));
        }
        // Outer neighbours: across the edge (link[i], link[i+1]) of tris[i].
        let mut edges: std::collections::HashMap<(u32, u32), (u32, usize)> =
            std::collections::HashMap::new();
        for (i, &t) in tris.iter().enumerate() {
            let f = &self.facets[t as usize];
            let wslot = f.v.iter().position(|&x| x == w)?;
            let (a, b) = (link[i], link[(i + 1) % k]);
            edges.insert((a.min(b), a.max(b)), (f.nbr[wslot], usize::MAX));
        }
        let mut made: Vec<Facet<N>> = Vec::new();
        for (tri, old) in &new_tris {
            for v3 in tri {
                let mut v = [0_u32; N];
                v.copy_from_slice(&v3[..N]);
                let nf = self.make_facet(v)?;
                if nf.key != self.facets[old[0] as usize].key {
                    return None;
                }
                made.push(nf);
            }
        }
        // Every outer edge must be used once, every other edge twice.
        let mut uses: std::collections::HashMap<(u32, u32), usize> =
            std::collections::HashMap::new();
        for nf in &made {
            for s in 0..N {
                let (a, b) = (nf.v[(s + 1) % 3], nf.v[(s + 2) % 3]);
                *uses.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        for (e, &count) in &uses {
            let want = if edges.contains_key(e) { 1 } else { 2 };
            if count != want {
                return None;
            }
        }
        if edges.keys().any(|e| !uses.contains_key(e)) {
            return None;
        }
        // Commit.
        let mut ids = Vec::with_capacity(made.len());
        for _ in 0..made.len() {
            ids.push(self.alloc()?);
        }
        let old_all: Vec<u32> = tris.clone();
        for (j, mut nf) in made.into_iter().enumerate() {
            let id = ids[j];
            for s in 0..N {
                let (a, b) = (nf.v[(s + 1) % 3], nf.v[(s + 2) % 3]);
                let e = (a.min(b), a.max(b));
                match edges.get(&e).copied() {
                    Some((g, usize::MAX)) => {
                        // Outer edge: link to the old outside neighbour.
                        nf.nbr[s] = g;
                        let gf = &mut self.facets[g as usize];
                        for r in 0..N {
                            let (x, y) = (gf.v[(r + 1) % 3], gf.v[(r + 2) % 3]);
                            if (x.min(y), x.max(y)) == e {
                                gf.nbr[r] = id;
                            }
                        }
                        edges.remove(&e);
                    }
                    Some((other, oslot)) => {
                        nf.nbr[s] = other;
                        self.facets[other as usize].nbr[oslot] = id;
                        edges.remove(&e);
                    }
                    None => {
                        edges.insert(e, (id, s));
                    }
                }
            }
            self.facets[id as usize] = nf;
        }
        for &t in &old_all {
            self.facets[t as usize].alive = false;
            self.free.push(t);
        }
        self.alive = self.alive + ids.len() - old_all.len();
        Some(Simplified { new_facets: ids })
    }

    fn simplify_2d(&mut self, w: u32, start: u32) -> Option<Simplified> {
        let f0 = &self.facets[start as usize];
        let i = f0.v.iter().position(|&x| x == w)?;
        // f0 = (w, b) if i == 0, else (a, w); the other edge through w is across the ridge
        // {w}, which is opposite the other vertex.
        let other = f0.nbr[1 - i];
        let (e1, e2) = if i == 1 {
            (start, other)
        } else {
            (other, start)
        };
        let (f1, f2) = (&self.facets[e1 as usize], &self.facets[e2 as usize]);
        if f1.key != f2.key || f1.v[1] != w || f2.v[0] != w {
            return None;
        }
        let (a, b) = (f1.v[0], f2.v[1]);
        let mut nf = self.make_facet([a, b].map(|x| x).as_slice().try_into().ok()?)?;
        if nf.key != f1.key {
            return None;
        }
        let (n_a, n_b) = (f1.nbr[1], f2.nbr[0]);
        let id = self.alloc()?;
        // nbr[0]: across the ridge opposite a = {b}; nbr[1]: across {a}.
        nf.nbr[0] = n_b;
        nf.nbr[1] = n_a;
        for (g, old) in [(n_b, e2), (n_a, e1)] {
            let gf = &mut self.facets[g as usize];
            for r in 0..N {
                if gf.nbr[r] == old {
                    gf.nbr[r] = id;
                }
            }
        }
        self.facets[id as usize] = nf;
        for t in [e1, e2] {
            self.facets[t as usize].alive = false;
            self.free.push(t);
        }
        self.alive -= 1;
        Some(Simplified {
            new_facets: vec![id],
        })
    }

    /// Checks the links and the convexity against every inserted point (tests only).
    #[must_use]
    pub fn is_consistent(&self) -> bool {
        for f in self.alive_facets() {
            let fac = &self.facets[f as usize];
            for k in 0..N {
                let g = &self.facets[fac.nbr[k] as usize];
                if !g.alive || !g.nbr.contains(&f) {
                    return false;
                }
                for t in 0..N {
                    if t != k && !g.v.contains(&fac.v[t]) {
                        return false;
                    }
                }
            }
            if self.pts.iter().any(|p| self.side(f, p) > 0.0) {
                return false;
            }
        }
        true
    }
}

/// The normal of the hyperplane through `p` (`N` points): `perp(p1 - p0)` in 2D,
/// `(p1 - p0) x (p2 - p0)` in 3D; zeros for other `N`.
#[must_use]
pub fn plane_normal<const N: usize>(p: &[[f64; N]; N]) -> [f64; N] {
    let mut out = [0.0; N];
    let pts: Vec<&[f64]> = p.iter().map(<[f64; N]>::as_slice).collect();
    match N {
        2 => {
            out[0] = pts[1][1] - pts[0][1];
            out[1] = pts[0][0] - pts[1][0];
        }
        3 => {
            let a: Vec<f64> = (0..3).map(|k| pts[1][k] - pts[0][k]).collect();
            let b: Vec<f64> = (0..3).map(|k| pts[2][k] - pts[0][k]).collect();
            out[0] = a[1] * b[2] - a[2] * b[1];
            out[1] = a[2] * b[0] - a[0] * b[2];
            out[2] = a[0] * b[1] - a[1] * b[0];
        }
        _ => {}
    }
    out
}

/// The exact plane key of `normal . x = offset` (integer-valued inputs).
#[allow(clippy::cast_possible_truncation)]
fn plane_key<const N: usize>(normal: &[f64; N], offset: f64) -> ([i64; N], i64) {
    let mut n = [0_i64; N];
    let mut g = 0_i64;
    for k in 0..N {
        n[k] = normal[k].round() as i64;
        g = gcd(g, n[k].abs());
    }
    let mut o = offset.round() as i64;
    if g > 1 {
        for x in &mut n {
            *x /= g;
        }
        o /= g;
    }
    (n, o)
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// Triangulates the simple polygon `poly` (vertex ids, counter-clockwise seen along `normal`)
/// by ear clipping with exact orientation tests; `None` if no ear is found.
fn ear_clip<const N: usize>(
    pts: &[[f64; N]],
    poly: &[u32],
    normal: &[f64; N],
) -> Option<Vec<[u32; 3]>> {
    if N != 3 || poly.len() < 3 {
        return None;
    }
    let nrm = normal.as_slice();
    let drop = (0..3).max_by(|&i, &j| nrm[i].abs().total_cmp(&nrm[j].abs()))?;
    let (ax, ay) = match drop {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    let sign = if nrm[drop] > 0.0 { 1.0 } else { -1.0 };
    let xy = |i: u32| -> (f64, f64) {
        let p = pts[i as usize].as_slice();
        (p[ax], p[ay])
    };
    let turn = |o: u32, a: u32, b: u32| -> f64 {
        let (o, a, b) = (xy(o), xy(a), xy(b));
        sign * ((a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0))
    };
    let mut rest: Vec<u32> = poly.to_vec();
    let mut out = Vec::with_capacity(poly.len() - 2);
    while rest.len() > 3 {
        let m = rest.len();
        let mut found = None;
        for i in 0..m {
            let (p, c, n) = (rest[(i + m - 1) % m], rest[i], rest[(i + 1) % m]);
            if turn(p, c, n) <= 0.0 {
                continue;
            }
            let blocked = rest.iter().any(|&x| {
                x != p
                    && x != c
                    && x != n
                    && turn(p, c, x) >= 0.0
                    && turn(c, n, x) >= 0.0
                    && turn(n, p, x) >= 0.0
            });
            if !blocked {
                found = Some(i);
                break;
            }
        }
        let i = found?;
        let m = rest.len();
        out.push([rest[(i + m - 1) % m], rest[i], rest[(i + 1) % m]]);
        rest.remove(i);
    }
    if turn(rest[0], rest[1], rest[2]) <= 0.0 {
        return None;
    }
    out.push([rest[0], rest[1], rest[2]]);
    Some(out)
}

fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    let mut s = 0.0;
    for k in 0..N {
        s += a[k] * b[k];
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            self.0 >> 33
        }
    }

    fn insert_all<const N: usize>(hull: &mut Hull<N>, pts: &[[f64; N]]) {
        for p in pts {
            if let Some(f) = hull.find_visible(p) {
                let vis = hull.visible_from(f, p);
                hull.insert(*p, &vis).unwrap();
            }
        }
    }

    #[test]
    fn grid_points_3d() {
        // All points of a small lattice ball, in a scrambled order: many coplanar points.
        let mut rng = Lcg(5);
        let mut pts: Vec<[f64; 3]> = Vec::new();
        for x in -4..=4 {
            for y in -4..=4 {
                for z in -4..=4 {
                    if x * x + y * y + z * z <= 16 {
                        pts.push([f64::from(x), f64::from(y), f64::from(z)]);
                    }
                }
            }
        }
        for i in (1..pts.len()).rev() {
            let j = usize::try_from(rng.next()).unwrap() % (i + 1);
            pts.swap(i, j);
        }
        let simplex = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let mut hull = Hull::<3>::from_simplex(&simplex).unwrap();
        insert_all(&mut hull, &pts);
        assert!(hull.is_consistent());
        // Volume by the divergence theorem equals the gift-wrapping hull's.
        let mut vol = 0.0;
        for f in hull.alive_facets() {
            let v = hull.facet(f).v.map(|i| hull.points()[i as usize]);
            let det = v[0][0] * (v[1][1] * v[2][2] - v[1][2] * v[2][1])
                - v[0][1] * (v[1][0] * v[2][2] - v[1][2] * v[2][0])
                + v[0][2] * (v[1][0] * v[2][1] - v[1][1] * v[2][0]);
            vol += det / 6.0;
        }
        let rows = qpgen::math::geometry::hull_from_vertices(
            &pts.iter().map(|p| p.to_vec()).collect::<Vec<_>>(),
        )
        .unwrap();
        let (a, b): (Vec<Vec<f64>>, Vec<f64>) = rows.into_iter().unzip();
        let vs = qpgen::math::geometry::vertices(&a, &b, &[0.0; 3]).unwrap();
        let want = qpgen::math::geometry::volume(&a, &b, &[0.0; 3], &vs).unwrap();
        assert!((vol - want).abs() < 1e-9, "{vol} vs {want}");
    }

    #[test]
    fn simplified_hull_keeps_only_extreme_vertices() {
        let mut rng = Lcg(11);
        let mut pts: Vec<[f64; 3]> = Vec::new();
        for x in -5_i32..=5 {
            for y in -5_i32..=5 {
                for z in -3_i32..=3 {
                    if x * x + 2 * y * y + 3 * z * z <= 40 || (x == 5 && y.abs() <= 2) {
                        pts.push([f64::from(x), f64::from(y), f64::from(z)]);
                    }
                }
            }
        }
        // Nearest-first-like order (by distance), ties scrambled: many degenerate vertices.
        let mut keyed: Vec<(f64, u64, [f64; 3])> = pts
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2], rng.next(), *p))
            .collect();
        keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let simplex = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let mut hull = Hull::<3>::from_simplex(&simplex).unwrap();
        let mut simplified = 0;
        for (_, _, p) in &keyed {
            let Some(f) = hull.find_visible(p) else {
                continue;
            };
            let vis = hull.visible_from(f, p);
            let ins = hull.insert(*p, &vis).unwrap();
            for &w in &ins.horizon {
                if let Some(start) = hull.facet_with(w) {
                    if hull.simplify(w, start).is_some() {
                        simplified += 1;
                    }
                }
            }
            assert!(hull.is_consistent());
        }
        assert!(simplified > 50, "{simplified}");
        let mut used: Vec<u32> = hull.alive_facets().flat_map(|f| hull.facet(f).v).collect();
        used.sort_unstable();
        used.dedup();
        let rows = qpgen::math::geometry::hull_from_vertices(
            &pts.iter().map(|p| p.to_vec()).collect::<Vec<_>>(),
        )
        .unwrap();
        let (a, b): (Vec<Vec<f64>>, Vec<f64>) = rows.into_iter().unzip();
        let vs = qpgen::math::geometry::vertices(&a, &b, &[0.0; 3]).unwrap();
        assert_eq!(used.len(), vs.len());
        for &i in &used {
            let p = hull.points()[i as usize];
            let is_vertex = vs
                .iter()
                .any(|v| v.iter().zip(&p).all(|(a, b)| (a - b).abs() < 1e-9));
            assert!(is_vertex, "{p:?} is not a vertex");
        }
    }

    #[test]
    fn simplify_2d_merges_collinear_edges() {
        let mut hull = Hull::<2>::from_simplex(&[[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]]).unwrap();
        for p in [[4.0, 0.0], [4.0, 2.0], [4.0, 4.0], [2.0, 4.0], [0.0, 4.0]] {
            let f = hull.find_visible(&p).unwrap();
            let vis = hull.visible_from(f, &p);
            let ins = hull.insert(p, &vis).unwrap();
            for &w in &ins.horizon {
                if let Some(start) = hull.facet_with(w) {
                    let _ = hull.simplify(w, start);
                }
            }
            assert!(hull.is_consistent());
        }
        assert_eq!(hull.num_facets(), 4);
    }

    #[test]
    fn polygon_2d() {
        let mut hull = Hull::<2>::from_simplex(&[[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]]).unwrap();
        let pts = [
            [4.0, 0.0],
            [4.0, 4.0],
            [1.0, 1.0],
            [0.0, 4.0],
            [2.0, 4.0],
            [-1.0, 2.0],
        ];
        insert_all(&mut hull, &pts);
        assert!(hull.is_consistent());
        assert_eq!(hull.find_visible(&[3.0, 3.0]), None);
        assert!(hull.find_visible(&[5.0, 3.0]).is_some());
    }
}
