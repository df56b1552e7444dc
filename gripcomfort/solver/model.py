"""ModelBuilder (plain lists) -> finalize() -> Model (read-only arrays), and State.

Units kg-mm-ms: length mm, time ms, mass kg, force kN, stress GPa, energy J. Node arrays are
indexed 0..n-1 in deck node order. Everything that never changes during a run (rest shapes,
volumes, lumped masses, material constants, loads) is computed once in `finalize`.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from gripcomfort import InputError

from . import materials as mats

DOFS = {"x": 0, "y": 1, "z": 2}
BC_FIXED, BC_DISPLACEMENT, BC_VELOCITY = 0, 1, 2
_BC_KINDS = {"fixed": BC_FIXED, "displacement": BC_DISPLACEMENT, "velocity": BC_VELOCITY}

# Brick node order (Radioss /BRICK, as the usual hexahedron): natural coordinates of nodes 1..8
_HEX_XI = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                    [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
_HEX_FACES = np.array([[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6],
                       [3, 0, 4, 7]])


def _dofs(dofs):
    out = []
    for d in dofs.lower():
        if d not in DOFS:
            raise InputError(f"direction {d!r}: expected x, y or z")
        out.append(DOFS[d])
    return out


@dataclass
class ModelBuilder:
    """Editable description of a model. Fill it, then call `finalize()`."""

    node_x: list = field(default_factory=list)        # (3,) rest positions, mm
    node_ids: list = field(default_factory=list)      # deck ids (for messages and output)
    materials: list = field(default_factory=list)     # materials.Material
    tets: list = field(default_factory=list)          # (nodes (m,4), material, ids)
    shells: list = field(default_factory=list)        # (nodes (m,3), material, thickness, ids)
    bricks: list = field(default_factory=list)        # (nodes (m,8), material, ids)
    functions: list = field(default_factory=list)     # (x (k,), y (k,)) piecewise linear
    prescribed: list = field(default_factory=list)    # (nodes, dof, kind, function, scale)
    forces: list = field(default_factory=list)        # (nodes, dof, function, scale)
    node_mass_extra: list = field(default_factory=list)  # (nodes, kg) added point masses
    end_time: float = 1.0                             # ms, /RUN Tstop
    _skeleton: object = None
    _contact: object = None

    # -- nodes, materials, elements --------------------------------------------------------------
    def add_nodes(self, x, ids=None):
        """Append nodes (k, 3) mm; returns their indices."""
        x = np.asarray(x, dtype=float).reshape(-1, 3)
        start = len(self.node_x)
        self.node_x.extend(x)
        if ids is None:
            ids = np.arange(start + 1, start + 1 + len(x))
        self.node_ids.extend(int(i) for i in ids)
        return np.arange(start, start + len(x))

    def add_node_mass(self, nodes, mass):
        """Add point masses (kg) to nodes, e.g. of rigid elements that are not computed."""
        nodes = np.asarray(nodes, dtype=np.int64).ravel()
        self.node_mass_extra.append((nodes, np.broadcast_to(np.asarray(mass, float),
                                                            nodes.shape).copy()))

    def add_material(self, material):
        """Register a materials.Material; returns its index."""
        self.materials.append(material)
        return len(self.materials) - 1

    def add_tets(self, nodes, material, ids=None):
        self.tets.append((np.asarray(nodes, dtype=np.int64).reshape(-1, 4), material, ids))

    def add_shells(self, nodes, material, thickness, ids=None):
        nodes = np.asarray(nodes, dtype=np.int64).reshape(-1, 3)
        thick = np.broadcast_to(np.asarray(thickness, dtype=float), (len(nodes),)).copy()
        self.shells.append((nodes, material, thick, ids))

    def add_bricks(self, nodes, material, ids=None):
        self.bricks.append((np.asarray(nodes, dtype=np.int64).reshape(-1, 8), material, ids))

    # -- loads and boundary conditions ---------------------------------------------------------
    def add_function(self, x, y):
        """Piecewise-linear function of time (ms), constant beyond its ends; returns its index."""
        x = np.asarray(x, dtype=float).ravel()
        y = np.asarray(y, dtype=float).ravel()
        if x.size == 0 or x.size != y.size or np.any(np.diff(x) < 0):
            raise InputError("function: need equally many x and y values with x non-decreasing")
        self.functions.append((x, y))
        return len(self.functions) - 1

    def fix(self, nodes, dofs="xyz"):
        """Fix the given directions of the nodes (Radioss /BCS)."""
        for d in _dofs(dofs):
            self.prescribed.append((np.asarray(nodes, dtype=np.int64).ravel(), d, BC_FIXED, -1, 0.0))

    def prescribe(self, nodes, dof, kind, function, scale=1.0):
        """Imposed displacement or velocity u_dof(t) = scale * function(t) (/IMPDISP, /IMPVEL)."""
        if kind not in _BC_KINDS:
            raise InputError(f"prescribed motion {kind!r}: expected displacement or velocity")
        for d in _dofs(dof):
            self.prescribed.append((np.asarray(nodes, dtype=np.int64).ravel(), d,
                                    _BC_KINDS[kind], int(function), float(scale)))

    def add_force(self, nodes, dof, function, scale=1.0):
        """Nodal force f_dof(t) = scale * function(t) kN on each node (/CLOAD)."""
        for d in _dofs(dof):
            self.forces.append((np.asarray(nodes, dtype=np.int64).ravel(), d, int(function),
                                float(scale)))

    @property
    def skeleton(self):
        """The SkeletonBuilder of this model (rigid bodies and joints, solver/skeleton.py)."""
        if self._skeleton is None:
            from .skeleton import SkeletonBuilder
            self._skeleton = SkeletonBuilder()
        return self._skeleton

    @property
    def contact(self):
        """The ContactBuilder of this model (penalty contact interfaces, solver/contact.py)."""
        if self._contact is None:
            from .contact import ContactBuilder
            self._contact = ContactBuilder()
        return self._contact

    # -- finalize --------------------------------------------------------------------------------
    def finalize(self, pressure_average=False, mass_scaling=None, threads=0):
        """Freeze into a Model.

        pressure_average : use the averaged nodal pressure tet for Ogden materials (against
            volumetric locking of nearly incompressible fat on linear tets).
        mass_scaling : None (physical masses), a target time step in ms (elements whose stable
            step is smaller get their mass raised to reach it, as /DT/NODA/CST), or "uniform"
            (every element scaled to the largest element step: all elements equally fast, for
            the quasi-static driver, where masses are fictitious; contact nodes also get the
            mass that keeps their penalty springs' step at twice that step).
        threads : > 1 evaluates the tet forces in that many parallel chunks (numba prange);
            0 or 1 is the serial kernel (the default: on a loaded 2-core machine it was faster).
        """
        x0 = np.asarray(self.node_x, dtype=float).reshape(-1, 3)
        n = len(x0)
        ids = np.asarray(self.node_ids, dtype=np.int64)
        if len(self.materials) == 0:
            mat_params = np.zeros((1, mats.MAT_WIDTH))
        else:
            mat_params = np.stack([m.params for m in self.materials])
        a = {}
        a["tet_nodes"], a["tet_mat"], tet_ids = self._stack(self.tets, 4, n, "tetra")
        a["shell_nodes"], a["shell_mat"], shell_ids = self._stack(
            [(s[0], s[1], s[3]) for s in self.shells], 3, n, "shell")
        a["brick_nodes"], a["brick_mat"], brick_ids = self._stack(self.bricks, 8, n, "brick")
        a["shell_thick"] = (np.concatenate([s[2] for s in self.shells]) if self.shells
                            else np.zeros(0))
        _tet_geometry(x0, a, tet_ids)
        _shell_geometry(x0, a, shell_ids)
        _brick_geometry(x0, a, brick_ids)
        rho = np.where(mat_params[:, mats.P_RHO] > 0, mat_params[:, mats.P_RHO], 1.0)
        modulus = np.where(mat_params[:, mats.P_MODULUS] > 0, mat_params[:, mats.P_MODULUS], 1.0)
        _critical_lengths(a, mat_params)
        # element stable steps h / c and masses
        tet_dt = a["tet_h0"] / np.sqrt(modulus[a["tet_mat"]] / rho[a["tet_mat"]])
        nu = mat_params[:, mats.P_NU]
        shell_c2 = np.maximum(mat_params[:, mats.P_E], 1e-300) / (rho * (1.0 - nu * nu))
        shell_dt = a["shell_h0"] / np.sqrt(shell_c2[a["shell_mat"]])
        brick_dt = a["brick_h0"] / np.sqrt(modulus[a["brick_mat"]] / rho[a["brick_mat"]])
        all_dt = np.concatenate([tet_dt, shell_dt, brick_dt])
        if mass_scaling is None:
            target = 0.0
        elif mass_scaling == "uniform":
            target = float(all_dt.max()) if all_dt.size else 0.0
        else:
            target = float(mass_scaling)
        a["tet_mscale"] = np.maximum(1.0, (target / tet_dt) ** 2) if tet_dt.size else np.ones(0)
        a["shell_mscale"] = np.maximum(1.0, (target / shell_dt) ** 2) if shell_dt.size else np.ones(0)
        a["brick_mscale"] = np.maximum(1.0, (target / brick_dt) ** 2) if brick_dt.size else np.ones(0)
        mass = np.zeros(n)
        np.add.at(mass, a["tet_nodes"].ravel(),
                  np.repeat(rho[a["tet_mat"]] * a["tet_volume"] * a["tet_mscale"] / 4.0, 4))
        np.add.at(mass, a["shell_nodes"].ravel(),
                  np.repeat(rho[a["shell_mat"]] * a["shell_area"] * a["shell_thick"]
                            * a["shell_mscale"] / 3.0, 3))
        np.add.at(mass, a["brick_nodes"].ravel(),
                  ((rho[a["brick_mat"]] * a["brick_mscale"])[:, None] * a["brick_nodemass"]).ravel())
        for nodes, m in self.node_mass_extra:
            np.add.at(mass, nodes, m)
        node_vol0 = np.zeros(n)
        ogden_tet = mat_params[a["tet_mat"], mats.P_KIND] == mats.KIND_OGDEN
        np.add.at(node_vol0, a["tet_nodes"][ogden_tet].ravel(),
                  np.repeat(a["tet_volume"][ogden_tet] / 4.0, 4))
        node_vol0[node_vol0 == 0.0] = 1.0
        del a["brick_nodemass"]

        # functions
        fx = [f[0] for f in self.functions] or [np.zeros(1)]
        fy = [f[1] for f in self.functions] or [np.zeros(1)]
        func_start = np.concatenate([[0], np.cumsum([len(v) for v in fx])]).astype(np.int64)
        nfun = len(self.functions)

        def check_fun(k, what):
            if k != -1 and not 0 <= k < nfun:
                raise InputError(f"{what}: function index {k} does not exist")

        # prescribed motion: one row per (node, dof); later rows override earlier ones
        bc = {}
        for nodes, d, kind, fun, scale in self.prescribed:
            if kind != BC_FIXED:
                check_fun(fun, "prescribed motion")
            for i in nodes:
                bc[(int(i), d)] = (kind, fun, scale)
        keys = sorted(bc)
        bc_node = np.array([k[0] for k in keys], dtype=np.int64)
        bc_dof = np.array([k[1] for k in keys], dtype=np.int64)
        bc_kind = np.array([bc[k][0] for k in keys], dtype=np.int64)
        bc_func = np.array([bc[k][1] for k in keys], dtype=np.int64)
        bc_scale = np.array([bc[k][2] for k in keys], dtype=float)
        if bc_node.size and (bc_node.min() < 0 or bc_node.max() >= n):
            raise InputError("prescribed motion on a node index outside the model")
        rows = [(int(i), d, fun, scale) for nodes, d, fun, scale in self.forces for i in nodes]
        for r in rows:
            check_fun(r[2], "nodal force")
            if not 0 <= r[0] < n:
                raise InputError("nodal force on a node index outside the model")
        load_node = np.array([r[0] for r in rows], dtype=np.int64)
        load_dof = np.array([r[1] for r in rows], dtype=np.int64)
        load_func = np.array([r[2] for r in rows], dtype=np.int64)
        load_scale = np.array([r[3] for r in rows], dtype=float)
        dof_free = np.ones((n, 3))
        dof_free[bc_node, bc_dof] = 0.0

        contact = None
        if self._contact is not None and self._contact.interfaces:
            contact = self._contact.finalize(x0)
            if mass_scaling == "uniform" and target > 0.0:
                # contact springs get the same treatment as elements: a node whose penalty
                # stiffness k would make its own step 2 sqrt(m / k) shorter than twice the
                # element step gets mass m = k target^2 (the combined step is then at least
                # 0.89 x the element step). Masses are fictitious in the quasi-static driver.
                from .contact import contact_node_stiffness
                mass = np.maximum(mass, contact_node_stiffness(contact) * target * target)

        skeleton = None
        if self._skeleton is not None and getattr(self._skeleton, "bodies", None):
            skeleton = self._skeleton.finalize(x0, mass)
            attached = np.asarray(skeleton.attached_nodes, dtype=np.int64)
            dof_free[attached, :] = 0.0
        # nodes of no element and no body (skew or axis nodes) have no mass: they stay put
        orphan = (mass <= 0.0) & dof_free.any(axis=1)
        if np.any(orphan[load_node] if load_node.size else False):
            bad = ids[load_node[orphan[load_node]][0]]
            raise InputError(f"node {bad} carries a force but has no mass (it belongs to no "
                             "element and no rigid body)")
        dof_free[orphan] = 0.0
        node_free = dof_free.any(axis=1)
        dof_prescribed = np.zeros((n, 3))
        dof_prescribed[bc_node, bc_dof] = 1.0
        extra_rate = 0.0          # 1/dt^2 of contact springs and joint springs (static)
        if contact is not None:
            from .contact import contact_stable_dt
            extra_rate += 1.0 / contact_stable_dt(contact, mass, mask=node_free) ** 2
        if skeleton is not None:
            from .skeleton import skeleton_stable_dt
            node_k = None
            if contact is not None:  # contact springs on bone / rigid-object nodes
                from .contact import contact_node_stiffness
                node_k = contact_node_stiffness(contact)
            extra_rate += 1.0 / skeleton_stable_dt(skeleton, skeleton.make_state(), node_k) ** 2

        model = Model(
            node_x=x0, node_ids=ids, node_mass=mass, node_vol0=node_vol0, dof_free=dof_free,
            node_free=node_free, dof_prescribed=dof_prescribed,
            mat_params=mat_params, mat_names=tuple(m.name for m in self.materials),
            tet_ids=tet_ids, shell_ids=shell_ids, brick_ids=brick_ids,
            func_start=func_start, func_x=np.concatenate(fx), func_y=np.concatenate(fy),
            bc_node=bc_node, bc_dof=bc_dof, bc_kind=bc_kind, bc_func=bc_func, bc_scale=bc_scale,
            load_node=load_node, load_dof=load_dof, load_func=load_func, load_scale=load_scale,
            pressure_average=bool(pressure_average), mass_scaling=mass_scaling,
            end_time=float(self.end_time), skeleton=skeleton, contact=contact,
            extra_rate=extra_rate, threads=int(threads),
            length=float(np.linalg.norm(np.ptp(x0, axis=0))) if n else 1.0,
            **a)
        for name, value in vars(model).items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
        return model

    @staticmethod
    def _stack(blocks, k, n, what):
        if not blocks:
            return (np.zeros((0, k), dtype=np.int64), np.zeros(0, dtype=np.int64),
                    np.zeros(0, dtype=np.int64))
        nodes = np.concatenate([b[0] for b in blocks]).astype(np.int64)
        mat = np.concatenate([np.full(len(b[0]), int(b[1]), dtype=np.int64) for b in blocks])
        ids = np.concatenate([np.arange(1, len(b[0]) + 1) if b[2] is None else np.asarray(b[2])
                              for b in blocks]).astype(np.int64)
        if nodes.size and (nodes.min() < 0 or nodes.max() >= n):
            bad = ids[np.any((nodes < 0) | (nodes >= n), axis=1)][0]
            raise InputError(f"{what} {bad}: refers to a node that does not exist")
        return nodes, mat, ids


def _voigt_b(grad):
    """Strain-displacement matrices (m, g, 6, 3k) from shape gradients (m, g, k, 3)."""
    m, g, k, _ = grad.shape
    B = np.zeros((m, g, 6, 3 * k))
    gx, gy, gz = grad[..., 0], grad[..., 1], grad[..., 2]
    B[:, :, 0, 0::3], B[:, :, 1, 1::3], B[:, :, 2, 2::3] = gx, gy, gz
    B[:, :, 3, 1::3], B[:, :, 3, 2::3] = gz, gy
    B[:, :, 4, 0::3], B[:, :, 4, 2::3] = gz, gx
    B[:, :, 5, 0::3], B[:, :, 5, 1::3] = gy, gx
    return B


def _solid_critical_length(grad, weight, node_mass_share, lam, G, modulus, rho):
    """Length h with h / c = the element's exact critical step 2 / omega_e at rest.

    omega_e^2 is the largest eigenvalue of the element's lumped-mass problem K_e u = w^2 M_e u
    (small-strain Hooke with the material's initial lam, G); by the element eigenvalue theorem
    it bounds the assembled system's omega_max^2, so min h / c is a safe stable step.
    grad (m, g, k, 3) shape gradients at g points of weight (m, g); node_mass_share (m, k) the
    lumped mass per unit density.
    """
    m = len(grad)
    if m == 0:
        return np.zeros(0)
    D = np.zeros((m, 6, 6))
    D[:, :3, :3] = lam[:, None, None]
    D[:, [0, 1, 2], [0, 1, 2]] += 2.0 * G[:, None]
    D[:, [3, 4, 5], [3, 4, 5]] = G[:, None]
    B = _voigt_b(grad)
    DB = D[:, None] @ B                                          # (m, g, 6, 3k)
    K = np.sum((np.swapaxes(B, 2, 3) @ DB) * weight[:, :, None, None], axis=1)
    minv = 1.0 / np.sqrt(np.repeat(node_mass_share * rho[:, None], 3, axis=1))
    w2 = np.linalg.eigvalsh(K * minv[:, :, None] * minv[:, None, :])[:, -1]
    return 2.0 * np.sqrt(modulus / rho) / np.sqrt(w2)


def _critical_lengths(a, mp):
    """Replace the geometric element lengths by the exact critical lengths at rest."""
    G = mp[:, mats.P_G]
    lam = mp[:, mats.P_K] - 2.0 * G / 3.0
    rho, modulus = mp[:, mats.P_RHO], mp[:, mats.P_MODULUS]
    if len(a["tet_nodes"]):
        inv = a["tet_inv_dm"]
        grad = np.concatenate([-inv.sum(axis=1, keepdims=True), inv], axis=1)[:, None]
        k = a["tet_mat"]
        share = np.repeat(a["tet_volume"][:, None] / 4.0, 4, axis=1)
        a["tet_h0"] = _solid_critical_length(grad, a["tet_volume"][:, None], share, lam[k],
                                             G[k], modulus[k], rho[k])
    if len(a["brick_nodes"]):
        k = a["brick_mat"]
        a["brick_h0"] = _solid_critical_length(a["brick_grad"], a["brick_weight"],
                                               a["brick_nodemass"], lam[k], G[k], modulus[k],
                                               rho[k])
    if len(a["shell_nodes"]):
        k = a["shell_mat"]
        E, nu = mp[k, mats.P_E], mp[k, mats.P_NU]
        inv = a["shell_inv_dm"]
        g = np.concatenate([-inv.sum(axis=1, keepdims=True), inv], axis=1)    # (s, 3, 2)
        m = len(g)
        B = np.zeros((m, 3, 6))
        B[:, 0, 0::2], B[:, 1, 1::2] = g[..., 0], g[..., 1]
        B[:, 2, 0::2], B[:, 2, 1::2] = g[..., 1], g[..., 0]
        D = np.zeros((m, 3, 3))
        c = E / (1.0 - nu * nu)
        D[:, 0, 0] = D[:, 1, 1] = c
        D[:, 0, 1] = D[:, 1, 0] = c * nu
        D[:, 2, 2] = c * (1.0 - nu) / 2.0
        V = a["shell_area"] * a["shell_thick"]
        K = (np.swapaxes(B, 1, 2) @ (D @ B)) * V[:, None, None]
        mass = rho[k] * V / 3.0
        w2 = np.linalg.eigvalsh(K / mass[:, None, None])[:, -1]
        a["shell_h0"] = 2.0 * np.sqrt(c / rho[k]) / np.sqrt(w2)


def _tet_geometry(x0, a, ids):
    X = x0[a["tet_nodes"]]
    Dm = np.stack([X[:, 1] - X[:, 0], X[:, 2] - X[:, 0], X[:, 3] - X[:, 0]], axis=2)
    det = np.linalg.det(Dm) if len(X) else np.zeros(0)
    if np.any(det <= 0.0):
        bad = ids[det <= 0.0][:5].tolist()
        raise InputError(f"tetra {bad}: zero or negative volume (node order must give "
                         "det[x1-x0, x2-x0, x3-x0] > 0)")
    a["tet_inv_dm"] = np.linalg.inv(Dm) if len(X) else np.zeros((0, 3, 3))
    a["tet_volume"] = det / 6.0
    faces = [(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)]
    area = np.stack([0.5 * np.linalg.norm(np.cross(X[:, j] - X[:, i], X[:, k] - X[:, i]), axis=1)
                     for i, j, k in faces], axis=1) if len(X) else np.zeros((0, 4))
    a["tet_h0"] = 3.0 * a["tet_volume"] / area.max(axis=1) if len(X) else np.zeros(0)


def _shell_geometry(x0, a, ids):
    X = x0[a["shell_nodes"]]
    m = len(X)
    d1, d2 = X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]
    c = np.cross(d1, d2)
    area2 = np.linalg.norm(c, axis=1)
    if np.any(area2 <= 0.0):
        raise InputError(f"shell {ids[area2 <= 0.0][:5].tolist()}: zero area")
    if m and np.any(a["shell_thick"] <= 0.0):
        raise InputError(f"shell {ids[a['shell_thick'] <= 0.0][:5].tolist()}: thickness must be > 0")
    e1 = d1 / np.linalg.norm(d1, axis=1)[:, None] if m else np.zeros((0, 3))
    nrm = c / area2[:, None] if m else np.zeros((0, 3))
    e2 = np.cross(nrm, e1)
    frame = np.stack([e1, e2], axis=2)                  # (m, 3, 2)
    Dm = np.einsum("mik,mij->mkj", frame, np.stack([d1, d2], axis=2))
    a["shell_frame"] = frame
    a["shell_inv_dm"] = np.linalg.inv(Dm) if m else np.zeros((0, 2, 2))
    a["shell_area"] = 0.5 * area2
    longest = np.max(np.stack([np.linalg.norm(d1, axis=1), np.linalg.norm(d2, axis=1),
                               np.linalg.norm(X[:, 2] - X[:, 1], axis=1)], axis=1), axis=1) \
        if m else np.zeros(0)
    a["shell_h0"] = area2 / longest if m else np.zeros(0)


def _brick_geometry(x0, a, ids):
    X = x0[a["brick_nodes"]]
    m = len(X)
    g = 1.0 / np.sqrt(3.0)
    gp = _HEX_XI * g                                     # 8 Gauss points, weight 1
    N = np.prod(1.0 + gp[:, None, :] * _HEX_XI[None, :, :], axis=2) / 8.0      # (8 g, 8 a)
    dN = np.empty((8, 8, 3))
    for k in range(3):
        other = [j for j in range(3) if j != k]
        dN[:, :, k] = (_HEX_XI[None, :, k] / 8.0
                       * np.prod(1.0 + gp[:, None, other] * _HEX_XI[None, :, other], axis=2))
    Jm = np.einsum("gak,maj->mgjk", dN, X)              # dX_j/dxi_k
    detJ = np.linalg.det(Jm) if m else np.zeros((0, 8))
    if np.any(detJ <= 0.0):
        bad = ids[np.any(detJ <= 0.0, axis=1)][:5].tolist()
        raise InputError(f"brick {bad}: inverted or degenerate (negative Jacobian)")
    invJ = np.linalg.inv(Jm) if m else np.zeros((0, 8, 3, 3))
    a["brick_grad"] = np.einsum("gak,mgkj->mgaj", dN, invJ)     # dN_a/dX_j at point g
    a["brick_weight"] = detJ
    a["brick_nodemass"] = np.einsum("mg,ga->ma", detJ, N)       # integral of N_a (times rho)
    vol = detJ.sum(axis=1)
    if m:
        F = X[:, _HEX_FACES]
        area = 0.5 * np.linalg.norm(np.cross(F[:, :, 2] - F[:, :, 0], F[:, :, 3] - F[:, :, 1]),
                                    axis=2)
        a["brick_h0"] = vol / area.max(axis=1)
    else:
        a["brick_h0"] = np.zeros(0)


@dataclass(frozen=True, eq=False)
class Model:
    """Frozen model; all arrays read-only. Units kg-mm-ms.

    node_x (n,3) float64 rest positions mm; node_ids (n,) deck ids; node_mass (n,) kg lumped
    (mass-scaled if asked); node_vol0 (n,) mm^3 a quarter of the adjacent Ogden tets' volume;
    dof_free (n,3) 1.0 where the DOF is integrated (0 for prescribed and skeleton nodes);
    node_free (n,) any DOF free; dof_prescribed (n,3) 1.0 on fixed/imposed DOFs.
    skeleton: skeleton.Skeleton or None (bones, joints); contact: contact.Contact or None.
    mat_params (k, MAT_WIDTH) rows of materials.py.
    tet_nodes (m,4) int64; tet_inv_dm (m,3,3) 1/mm inverse rest edge matrix; tet_volume (m,)
    mm^3; tet_h0 (m,) mm critical length (h0 / c = the element's exact critical step at rest); tet_mat (m,); tet_mscale (m,) mass factor >= 1.
    shell_nodes (s,3); shell_frame (s,3,2) rest in-plane basis; shell_inv_dm (s,2,2);
    shell_area (s,) mm^2; shell_thick (s,) mm; shell_h0 (s,) mm critical length; shell_mat; shell_mscale.
    brick_nodes (b,8); brick_grad (b,8,8,3) dN_a/dX at the 8 Gauss points; brick_weight (b,8)
    mm^3; brick_h0 (b,); brick_mat; brick_mscale.
    func_start (nf+1,), func_x ms, func_y: piecewise-linear functions, concatenated.
    bc_node/bc_dof/bc_kind/bc_func/bc_scale: prescribed motion rows (kind 0 fixed,
    1 displacement mm, 2 velocity mm/ms). load_node/load_dof/load_func/load_scale: nodal
    forces kN.
    """

    node_x: np.ndarray
    node_ids: np.ndarray
    node_mass: np.ndarray
    node_vol0: np.ndarray
    dof_free: np.ndarray
    node_free: np.ndarray
    dof_prescribed: np.ndarray
    mat_params: np.ndarray
    mat_names: tuple
    tet_nodes: np.ndarray
    tet_inv_dm: np.ndarray
    tet_volume: np.ndarray
    tet_h0: np.ndarray
    tet_mat: np.ndarray
    tet_mscale: np.ndarray
    tet_ids: np.ndarray
    shell_nodes: np.ndarray
    shell_frame: np.ndarray
    shell_inv_dm: np.ndarray
    shell_area: np.ndarray
    shell_thick: np.ndarray
    shell_h0: np.ndarray
    shell_mat: np.ndarray
    shell_mscale: np.ndarray
    shell_ids: np.ndarray
    brick_nodes: np.ndarray
    brick_grad: np.ndarray
    brick_weight: np.ndarray
    brick_h0: np.ndarray
    brick_mat: np.ndarray
    brick_mscale: np.ndarray
    brick_ids: np.ndarray
    func_start: np.ndarray
    func_x: np.ndarray
    func_y: np.ndarray
    bc_node: np.ndarray
    bc_dof: np.ndarray
    bc_kind: np.ndarray
    bc_func: np.ndarray
    bc_scale: np.ndarray
    load_node: np.ndarray
    load_dof: np.ndarray
    load_func: np.ndarray
    load_scale: np.ndarray
    pressure_average: bool = False
    mass_scaling: object = None
    end_time: float = 1.0
    skeleton: object = None
    contact: object = None
    extra_rate: float = 0.0
    length: float = 1.0            # diagonal of the rest bounding box, mm
    threads: int = 0               # > 1: parallel tet kernel in that many chunks

    @property
    def node_count(self):
        return len(self.node_x)

    @property
    def tet_count(self):
        return len(self.tet_nodes)

    @property
    def shell_count(self):
        return len(self.shell_nodes)

    @property
    def brick_count(self):
        return len(self.brick_nodes)

    def replace(self, **changes):
        return replace(self, **changes)


class State:
    """What changes during a run, allocated once (the time loop allocates nothing).

    node_x, node_v (n,3) current positions mm and velocities mm/ms; node_f (n,3) net force kN;
    node_fel (n,3) elastic (element) force kN; node_a (n,3) accelerations; node_vol, node_p (n,)
    averaged-pressure work arrays; skeleton / contact: their states (or None); energies J: e_kin, e_int, w_ext (work of loads and contact on moving nodes), w_bc (work of
    the supports on prescribed DOFs); dt_stable ms at the last force evaluation; inverted count.
    """

    def __init__(self, model):
        n = model.node_count
        self.t = 0.0
        self.node_x = np.array(model.node_x, dtype=float)
        self.node_v = np.zeros((n, 3))
        self.node_f = np.zeros((n, 3))
        self.node_fel = np.zeros((n, 3))
        self.node_a = np.zeros((n, 3))
        self.node_f_old = np.zeros((n, 3))       # forces of the previous step (work bookkeeping)
        self.node_fel_old = np.zeros((n, 3))
        self.node_x_old = np.zeros((n, 3))
        self.node_vol = np.zeros(n)
        self.node_p = np.zeros(n)
        self.tet_p_dummy = np.zeros((1, 3, 3))
        self.tet_fbuf = None           # per-chunk force buffers of the parallel tet kernel
        self.tet_sums = None
        if model.threads > 1 and model.tet_count:
            self.tet_fbuf = np.zeros((model.threads, n, 3))
            self.tet_sums = np.zeros((model.threads, 3))
        from gripcomfort.solver.elements import batch_scratch
        self.tet_batch_buf, self.tet_batch_done = batch_scratch(max(model.threads, 1))
        self.e_kin = 0.0
        self.e_int = 0.0
        self.e_contact = 0.0       # penalty spring energy of contact (work of contact is in w_ext)
        self.w_ext = 0.0
        self.w_bc = 0.0
        self.dt_stable = np.inf
        self.inverted = 0
        self.fmax = 0.0            # largest |f| over free DOFs
        self.fa = 0.0              # sum f^2/m over free DOFs
        self.nan = False
        self.ready = False
        self.skeleton = None
        self.contact = None
        nd = 0
        if model.skeleton is not None:
            self.skeleton = model.skeleton.make_state()
            nd = model.skeleton.dof_count
        if model.contact is not None:
            self.contact = model.contact.make_state()
        # skeleton generalised force, acceleration, mass matrix and increment (nd = its DOFs)
        self.skel_Q = np.zeros(nd)
        self.skel_qdd = np.zeros(nd)
        self.skel_M = np.zeros((nd, nd))
        self.skel_mdiag = np.zeros(nd)
        self.skel_dq = np.zeros(nd)
