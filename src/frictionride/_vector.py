"""Explicit vector arithmetic for the kernels: four lanes at once, in the order written.

numba leaves LLVM's SLP vectoriser off, and LLVM's loop vectoriser does not take the vehicle
kernel's loops across its few lanes (a trip count known only at run time, and short), so
those sums ran one lane at a time. The intrinsics here emit LLVM's vector instructions
themselves, ``<4 x double>``: each is the IEEE operation of every lane, with no fast-math
flag, so each lane gets the bits of the same sum written for one lane, on any CPU (a CPU
with narrower vectors takes a vector in pieces, with the same results). They read and
write through the arrays' data pointers without bounds checks, as the kernels' loops do
with numba's defaults: the caller keeps the four lanes inside the arrays.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic

#: The lanes one vector holds.
WIDTH = 4


def _c_array(ty, ndim, name, dtype=types.float64):
    if not (
        isinstance(ty, types.Array) and ty.dtype == dtype and ty.ndim == ndim and ty.layout == "C"
    ):
        raise TypingError(f"{name}: a C-contiguous {ndim}-d {dtype} array, not {ty}")


def _vector_type():
    return ir.VectorType(ir.DoubleType(), WIDTH)


def _splat(builder, x):
    """A vector of four copies of the double x."""
    vec = _vector_type()
    i32 = ir.IntType(32)
    undef = ir.Constant(vec, ir.Undefined)
    broadcast = ir.Constant(ir.VectorType(i32, WIDTH), [0] * WIDTH)
    return builder.shuffle_vector(
        builder.insert_element(undef, x, ir.Constant(i32, 0)), undef, broadcast
    )


def _eight_sum(builder, p):
    """(((p0 + p1) + p2) + p3) + (((p4 + p5) + p6) + p7): the one order in which a block of
    eight weights' products is summed (:func:`head_block4`, :func:`head_run8`)."""
    first = builder.fadd(builder.fadd(builder.fadd(p[0], p[1]), p[2]), p[3])
    second = builder.fadd(builder.fadd(builder.fadd(p[4], p[5]), p[6]), p[7])
    return builder.fadd(first, second)


def _at(builder, data, index):
    """A vector pointer to the four doubles from data[index]."""
    return builder.bitcast(builder.gep(data, [index]), _vector_type().as_pointer())


@intrinsic
def head_block4(typingctx, h, lane, window, row, w0, w1, w2, w3, w4, w5, w6, w7):
    """h[lane : lane + 4] += (((w0 r0 + w1 r1) + w2 r2) + w3 r3) + (((w4 r4 + w5 r5) + w6 r6)
    + w7 r7), with rk = window[row + k, lane : lane + 4]: eight weights of a convolution's
    head against eight rows of its history, four lanes at once, each lane's sum in exactly
    this order (h: 1-d, window: 2-d [row, lane], both C-contiguous float64)."""
    _c_array(h, 1, "h")
    _c_array(window, 2, "window")
    for w in (w0, w1, w2, w3, w4, w5, w6, w7):
        if not isinstance(w, types.Float):
            raise TypingError(f"the weights are floats, not {w}")
    if not (isinstance(lane, types.Integer) and isinstance(row, types.Integer)):
        raise TypingError(f"lane and row are integers, not {lane} and {row}")
    sig = types.void(h, types.intp, window, types.intp, *(types.float64,) * 8)

    def codegen(context, builder, sig, args):
        h_ary = context.make_array(sig.args[0])(context, builder, args[0])
        w_ary = context.make_array(sig.args[2])(context, builder, args[2])
        lane_v, row_v = args[1], args[3]
        n_lanes = builder.extract_value(w_ary.shape, 1)

        def row_of(k):
            r = builder.add(row_v, ir.Constant(row_v.type, k))
            at = _at(builder, w_ary.data, builder.add(builder.mul(r, n_lanes), lane_v))
            return builder.load(at, align=8)

        p = [builder.fmul(_splat(builder, args[4 + k]), row_of(k)) for k in range(8)]
        at = _at(builder, h_ary.data, lane_v)
        total = builder.fadd(builder.load(at, align=8), _eight_sum(builder, p))
        builder.store(total, at, align=8)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def head_run8(typingctx, h, lane, window, first, wts, n_blocks):
    """h[lane : lane + 8] += the head's first 8 n_blocks weights wts[:8 n_blocks] against the
    rows window[first :, lane : lane + 8], eight weights at a time, each eight summed as
    :func:`head_block4` sums them and added to h in turn: eight lanes (two vectors) at once,
    each weight loaded and broadcast once for both, the sums kept in registers across the
    blocks. Every lane gets the bits of :func:`head_block4` called block after block
    (h, wts: 1-d; window: 2-d [row, lane]; all C-contiguous float64)."""
    _c_array(h, 1, "h")
    _c_array(wts, 1, "wts")
    _c_array(window, 2, "window")
    for name, ty in (("lane", lane), ("first", first), ("n_blocks", n_blocks)):
        if not isinstance(ty, types.Integer):
            raise TypingError(f"{name} is an integer, not {ty}")
    sig = types.void(h, types.intp, window, types.intp, wts, types.intp)

    def codegen(context, builder, sig, args):
        h_ary = context.make_array(sig.args[0])(context, builder, args[0])
        w_ary = context.make_array(sig.args[2])(context, builder, args[2])
        wt_ary = context.make_array(sig.args[4])(context, builder, args[4])
        lane_v, first_v, n_v = args[1], args[3], args[5]
        intp = lane_v.type
        n_lanes = builder.extract_value(w_ary.shape, 1)
        cols = [builder.add(lane_v, ir.Constant(intp, WIDTH * half)) for half in range(2)]
        h_at = [_at(builder, h_ary.data, col) for col in cols]
        acc = [cgutils.alloca_once_value(builder, builder.load(at, align=8)) for at in h_at]
        with cgutils.for_range(builder, n_v, intp=intp) as loop:
            m = builder.mul(loop.index, ir.Constant(intp, 8))
            w = [
                _splat(
                    builder,
                    builder.load(builder.gep(wt_ary.data, [builder.add(m, ir.Constant(intp, k))])),
                )
                for k in range(8)
            ]
            for half in range(2):
                p = []
                for k in range(8):
                    r = builder.add(builder.add(first_v, m), ir.Constant(intp, k))
                    at = _at(builder, w_ary.data, builder.add(builder.mul(r, n_lanes), cols[half]))
                    p.append(builder.fmul(w[k], builder.load(at, align=8)))
                block = _eight_sum(builder, p)
                builder.store(builder.fadd(builder.load(acc[half]), block), acc[half])
        for half in range(2):
            builder.store(builder.load(acc[half]), h_at[half], align=8)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def tail_block4(typingctx, h, lane, t_re, t_im, p, poles, residues, n_terms, entry):
    """The recursive tail of pair p's convolution, lanes lane .. lane + 3 at once: for k in
    0 .. n_terms - 1, with z = poles[p, k], c = residues[p, k] and the terms a = t_re + i
    t_im at [p, k, lane : lane + 4], the new terms tr = (Re z a_re + e) - Im z a_im, ti =
    Re z a_im + Im z a_re (e = entry[lane : lane + 4], the force entering the tail) are
    stored back and h[lane : lane + 4] += Re c tr - Im c ti, in this order in every lane.
    h, entry: 1-d; t_re, t_im: 3-d [pair, term, lane]; all C-contiguous float64; poles,
    residues: 2-d C-contiguous complex128 [pair, term]."""
    _c_array(h, 1, "h")
    _c_array(entry, 1, "entry")
    _c_array(t_re, 3, "t_re")
    _c_array(t_im, 3, "t_im")
    _c_array(poles, 2, "poles", types.complex128)
    _c_array(residues, 2, "residues", types.complex128)
    for name, ty in (("lane", lane), ("p", p), ("n_terms", n_terms)):
        if not isinstance(ty, types.Integer):
            raise TypingError(f"{name} is an integer, not {ty}")
    sig = types.void(h, types.intp, t_re, t_im, types.intp, poles, residues, types.intp, entry)

    def codegen(context, builder, sig, args):
        h_ary, tr_ary, ti_ary, pole_ary, res_ary, ent_ary = (
            context.make_array(sig.args[i])(context, builder, args[i]) for i in (0, 2, 3, 5, 6, 8)
        )
        lane_v, p_v, n_v = args[1], args[4], args[7]
        intp = lane_v.type
        n_max = builder.extract_value(tr_ary.shape, 1)
        n_lanes = builder.extract_value(tr_ary.shape, 2)
        n_poles = builder.extract_value(pole_ary.shape, 1)
        h_at = _at(builder, h_ary.data, lane_v)
        total = cgutils.alloca_once_value(builder, builder.load(h_at, align=8))
        ent = builder.load(_at(builder, ent_ary.data, lane_v), align=8)
        row = builder.mul(p_v, n_max)
        with cgutils.for_range(builder, n_v, intp=intp) as loop:
            k = loop.index
            at = builder.add(builder.mul(builder.add(row, k), n_lanes), lane_v)
            zk = builder.add(builder.mul(p_v, n_poles), k)
            z = builder.load(builder.gep(pole_ary.data, [zk]))
            c = builder.load(builder.gep(res_ary.data, [zk]))
            z_re, z_im = (_splat(builder, builder.extract_value(z, i)) for i in (0, 1))
            c_re, c_im = (_splat(builder, builder.extract_value(c, i)) for i in (0, 1))
            re_at, im_at = _at(builder, tr_ary.data, at), _at(builder, ti_ary.data, at)
            a_re = builder.load(re_at, align=8)
            a_im = builder.load(im_at, align=8)
            new_re = builder.fsub(
                builder.fadd(builder.fmul(z_re, a_re), ent), builder.fmul(z_im, a_im)
            )
            new_im = builder.fadd(builder.fmul(z_re, a_im), builder.fmul(z_im, a_re))
            builder.store(new_re, re_at, align=8)
            builder.store(new_im, im_at, align=8)
            step = builder.fsub(builder.fmul(c_re, new_re), builder.fmul(c_im, new_im))
            builder.store(builder.fadd(builder.load(total), step), total)
        builder.store(builder.load(total), h_at, align=8)
        return context.get_dummy_value()

    return sig, codegen


__all__ = ["WIDTH", "head_block4", "head_run8", "tail_block4"]
