// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: software traversal of obvhs's compressed wide BVH (CWBVH, 8-wide, quantised child boxes) for
// closest-hit and any-hit (shadow) queries.
//
// Ylitie, Karras, Laine, "Efficient Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs",
// HPG 2017. This is a line-by-line port of obvhs 0.4's `traverse!` macro and
// `CwBvhNode::intersect_ray_basic` (src/cwbvh/traverse_macro.rs, src/cwbvh/node.rs), which is the CPU
// twin the tests compare against. Differences, on purpose:
//   - the child slab test clips to the ray's [tmin, tmax] (obvhs clips to a fixed 1e-4 from below);
//   - every loop is bounded (MAX_TRAVERSAL_STEPS, stack depth BVH_STACK_SIZE): a ray that would exceed
//     either is reported through `capped` and counted by the caller, never left to hang the device;
//   - the loops are shaped for SIMD drivers (the root tested before the loop, each iteration a node
//     visit and then its triangles, the triangle loop a do-while): the same visits and triangle tests,
//     in the same order per ray, as the macro's loop.
//
// Node layout (80 bytes = 5 uvec4, little endian):
//   q0 = (p.x, p.y, p.z, e[0] | e[1]<<8 | e[2]<<16 | imask<<24)
//   q1 = (child_base_idx, primitive_base_idx, child_meta[0..4], child_meta[4..8])
//   q2 = (child_min_x[0..4], child_min_x[4..8], child_max_x[0..4], child_max_x[4..8])
//   q3 = the same for y, q4 for z.
// A group is a uvec2 (base index, bit mask): node groups carry hit children in bits 24..31 and the
// node's imask in bits 0..7; triangle groups carry one bit per triangle in bits 0..23.
#ifndef BVH_CWBVH_GLSL
#define BVH_CWBVH_GLSL
#ifdef BVH_STACK_INT64
#extension GL_ARB_gpu_shader_int64 : require
#endif
#include "geometry/triangle.glsl"
#include "integrator/profile.glsl"

// Traversal order of a node's children depends on the ray octant (bits inverted, repeated per byte).
uint bvh_octant_inv4(vec3 d) {
    return (d.x < 0.0 ? 0u : 0x04040404u) | (d.y < 0.0 ? 0u : 0x02020202u) | (d.z < 0.0 ? 0u : 0x01010101u);
}

// obvhs::ray::safe_inverse: 1/x, with |x| <= FLT_EPSILON mapped to +-1/FLT_EPSILON (sign of zero kept).
float bvh_safe_inverse(float x) {
    const float eps = 1.1920929e-7;
    float s = (floatBitsToUint(x) & 0x80000000u) != 0u ? -1.0 : 1.0;
    return abs(x) <= eps ? s / eps : 1.0 / x;
}

// The four bytes of a word as floats (exact), lowest byte first.
vec4 bvh_bytes4(uint w) {
    return vec4(uvec4(w, w >> 8, w >> 16, w >> 24) & 0xffu);
}

// min and max by a comparison and a select. GLSL's min/max become NIR fmin/fmax, which gallivm
// compiles NaN-aware (return the operand that is not NaN: a compare-unordered and a blend around each
// vminps/vmaxps); the slab distances here are never NaN (inv_d is finite, the boxes are finite).
vec4 bvh_min(vec4 a, vec4 b) { return mix(b, a, lessThan(a, b)); }
vec4 bvh_max(vec4 a, vec4 b) { return mix(b, a, greaterThan(a, b)); }

// Intersect the ray with the 8 quantised child boxes of `node`. Returns the hit mask in obvhs's encoding:
// inner children at bit 24 + (slot ^ octant), leaf triangles at their offsets in bits 0..23.
// Also returns the node's child/triangle base indices and imask.
uint bvh_intersect_node_data(uvec4 q0, uvec4 q1, uvec4 q2, uvec4 q3, uvec4 q4, vec3 o, vec3 inv_d, float tmin,
                             float tmax, uint oct_inv4, out uint child_base, out uint prim_base, out uint imask) {
    child_base = q1.x;
    prim_base = q1.y;
    imask = q0.w >> 24;

    vec3 p = uintBitsToFloat(q0.xyz);
    // Child box extent per axis: 2^(e-127), built directly as a float from the stored exponent byte.
    vec3 extent = uintBitsToFloat(uvec3(q0.w & 0xffu, (q0.w >> 8) & 0xffu, (q0.w >> 16) & 0xffu) << 23);
    vec3 adj_inv_d = extent * inv_d;
    vec3 adj_o = (p - o) * inv_d;

    // Four children at a time (children 0..3 from the low words, 4..7 from the high words), so the
    // slab tests run as vec4 arithmetic. Byte -> float conversions are exact, as in obvhs. Empty slots
    // (meta 0) carry no child bits, so testing their zero boxes is harmless.
    // (Against the one-child-at-a-time loop of intersect_ray_basic: the same speed within the noise of
    // a shared 2-core machine on lavapipe, Cornell box; kept for the vector form GPUs prefer.)
    // obvhs's swap by direction sign: along an axis whose inverse direction is negative the high planes
    // are the near ones, so the low and high words trade places (one select per word, where a min and a
    // max per child and axis would sort each pair; rounding is monotonic, so the planes are the same).
    uvec4 qx = inv_d.x < 0.0 ? q2.zwxy : q2;
    uvec4 qy = inv_d.y < 0.0 ? q3.zwxy : q3;
    uvec4 qz = inv_d.z < 0.0 ? q4.zwxy : q4;
    uint hitmask = 0u;
    for (uint h = 0u; h < 2u; ++h) {
        vec4 near_x = bvh_bytes4(h == 0u ? qx.x : qx.y), far_x = bvh_bytes4(h == 0u ? qx.z : qx.w);
        vec4 near_y = bvh_bytes4(h == 0u ? qy.x : qy.y), far_y = bvh_bytes4(h == 0u ? qy.z : qy.w);
        vec4 near_z = bvh_bytes4(h == 0u ? qz.x : qz.y), far_z = bvh_bytes4(h == 0u ? qz.z : qz.w);
        vec4 tx0 = near_x * adj_inv_d.x + adj_o.x, tx1 = far_x * adj_inv_d.x + adj_o.x;
        vec4 ty0 = near_y * adj_inv_d.y + adj_o.y, ty1 = far_y * adj_inv_d.y + adj_o.y;
        vec4 tz0 = near_z * adj_inv_d.z + adj_o.z, tz1 = far_z * adj_inv_d.z + adj_o.z;
        vec4 t_enter = bvh_max(bvh_max(tx0, ty0), bvh_max(tz0, vec4(tmin)));
        vec4 t_exit = bvh_min(bvh_min(tx1, ty1), bvh_min(tz1, vec4(tmax)));
        bvec4 hit = lessThanEqual(t_enter, t_exit);

        // The four children's meta bytes decoded a word at a time (Ylitie et al.'s byte-parallel form):
        // inner children have meta 0b001xxxxx with xxxxx = 24 + slot (bits 3 and 4 both set), and
        // their bit index is xor-ed with the octant; a child's bits are meta >> 5.
        uint meta4 = h == 0u ? q1.z : q1.w;
        uint inner4 = ((meta4 & (meta4 << 1u)) & 0x10101010u) >> 4u;  // 1 in each inner child's byte
        uint bit_index4 = (meta4 ^ (oct_inv4 & (inner4 * 7u))) & 0x1f1f1f1fu;
        uint child_bits4 = (meta4 >> 5u) & 0x07070707u;
        uvec4 bit_index = (uvec4(bit_index4) >> uvec4(0u, 8u, 16u, 24u)) & 0xffu;
        uvec4 child_bits = mix(uvec4(0u), (uvec4(child_bits4) >> uvec4(0u, 8u, 16u, 24u)) & 0xffu, hit);
        uvec4 bits = child_bits << bit_index;
        hitmask |= bits.x | bits.y | bits.z | bits.w;
    }
    return hitmask;
}

uint bvh_intersect_node(uint node, vec3 o, vec3 inv_d, float tmin, float tmax, uint oct_inv4,
                        out uint child_base, out uint prim_base, out uint imask) {
    uint i = texel_index5(node);
    return bvh_intersect_node_data(bvh_node_texel(i), bvh_node_texel(i + 1u), bvh_node_texel(i + 2u),
                                   bvh_node_texel(i + 3u), bvh_node_texel(i + 4u), o, inv_d, tmin, tmax, oct_inv4,
                                   child_base, prim_base, imask);
}

// The root node's texel k. Every ray visits the root, so the megakernel keeps a copy in its uniform
// globals (BVH_ROOT_IN_GLOBALS): a uniform load is one scalar load and a broadcast, where a texel fetch
// at a per-lane index is a gather.
uvec4 bvh_root_texel(uint k) {
#ifdef BVH_ROOT_IN_GLOBALS
    return globals.bvh_root[k];
#else
    return bvh_node_texel(k);
#endif
}

// Test the triangles of leaf group `tri_group` (at most 24: one bit cleared per iteration), closest
// first-found on ties. With any_hit, returns true at the first hit. A do-while, not a while: a SIMD
// driver runs a loop's body until its last lane has left and only tests at the bottom, so a while
// loop's exit test at the top would cost its group one more iteration, with every lane masked off,
// each time the loop is entered.
bool bvh_test_triangles(inout uvec2 tri_group, inout Ray rr, inout Hit hit, bool any_hit) {
    do {
        // Lanes without triangles (tri_group.y == 0) test the scene's triangle 0 and ignore it: no
        // `if` around the test, whose execution mask every assignment in it would be blended with.
        bool has = tri_group.y != 0u;
        PROFILE_COUNT_IF(has, PROFILE_TRI_TESTS);
        PROFILE_COUNT_GROUP(PROFILE_TRI_ITERATIONS);
        uint local = uint(findMSB(tri_group.y)) & 31u;  // findMSB(0) = -1: bit 31, never set there
        tri_group.y &= ~(1u << local);
        uint tri = has ? tri_group.x + local : 0u;
        vec2 bary;
        float t = intersect_triangle(tri_v0(tri), tri_e1(tri), tri_e2(tri), rr, bary);
        if (has && t < rr.tmax) {
            rr.tmax = t;
            hit.t = t;
            hit.tri = tri;
            hit.bary = bary;
            if (any_hit) {
                return true;
            }
        }
    } while (tri_group.y != 0u);
    return false;
}

// The bits, in a triangle group whose first triangle is `prim_base`, of the slots `skip` names: bit j
// of skip.y stands for slot skip.x + j - 16 (0 for a group that holds none of them). Selects of plain
// values: glslang makes a `?:` with an expression in an operand a branch, which the root's uniform
// prim_base and a constant skip (media shadow rays) would decide alone (tests/inline_uniforms.rs).
uint bvh_skip_bits(uint prim_base, uvec2 skip) {
    int d = int(prim_base - skip.x) + 16;  // group bit i is bit i + d of skip.y
    uint a = uint(min(abs(d), 31));
    uint down = skip.y >> a, up = skip.y << a;
    uint bits = d >= 0 ? down : up;
    return abs(d) < 32 ? bits : 0u;
}

// A traversal stack entry: a node group. With BVH_STACK_INT64 (the device has shaderInt64) it is one
// 64-bit word: a per-lane scratch store or load (an index that differs by lane) is a loop over the
// lanes with a branch per lane and component on lavapipe, so one component halves the loop (README
// "Speed").
#ifdef BVH_STACK_INT64
#define BvhStackEntry uint64_t
#define bvh_stack_entry(g) packUint2x32(g)
#define bvh_stack_group(e) unpackUint2x32(e)
#else
#define BvhStackEntry uvec2
#define bvh_stack_entry(g) (g)
#define bvh_stack_group(e) (e)
#endif

// Closest hit along r within [r.tmin, r.tmax]. With any_hit, returns at the first triangle hit found
// (the hit's t is then not the closest). `capped` is set when a loop bound cut the query short.
// `skip` = (the triangle the ray leaves from, the slots in its plane: SurfaceInteraction.coplanar;
// (INVALID_INDEX, 0) for none): a ray that starts on a flat triangle's plane (offset to the side it
// leaves towards) cannot meet that plane again, so those triangles are dropped from their groups
// untested. Every secondary ray starts inside its own leaf's box, whose quantised extent is at least
// one step of the parent's grid thick, and so tested them (README "Speed").
bool bvh_trace(Ray r, bool any_hit, uvec2 skip, out Hit hit, out bool capped) {
    hit.t = r.tmax;
    hit.tri = INVALID_INDEX;
    hit.bary = vec2(0.0);
    capped = false;

    vec3 inv_d = vec3(bvh_safe_inverse(r.d.x), bvh_safe_inverse(r.d.y), bvh_safe_inverse(r.d.z));
    uint oct_inv4 = bvh_octant_inv4(r.d);

    BvhStackEntry stack[BVH_STACK_SIZE];
    uint sp = 0u;
    Ray rr = r;

    // The root is tested before the loop, in straight-line code: a SIMD driver runs every loop
    // iteration for all lanes (branches are predicated), so the loop no longer spends its first
    // iteration, with an empty triangle loop, on the node every ray visits.
    uint root_child_base, root_prim_base, root_imask;
    uint root_hits = bvh_intersect_node_data(bvh_root_texel(0u), bvh_root_texel(1u), bvh_root_texel(2u),
                                             bvh_root_texel(3u), bvh_root_texel(4u), rr.o, inv_d, rr.tmin, rr.tmax,
                                             oct_inv4, root_child_base, root_prim_base, root_imask);
    uvec2 node_group = uvec2(root_child_base, (root_hits & 0xff000000u) | root_imask);
    uvec2 tri_group = uvec2(root_prim_base, root_hits & 0x00ffffffu & ~bvh_skip_bits(root_prim_base, skip));
    if (tri_group.y == 0u && (node_group.y & 0xff000000u) == 0u) {
        return false;  // the ray misses the root's children
    }

    // The root's leaves first; then each iteration visits a node and tests the triangles of its leaves.
    // (Triangles first and the visit after, as before, left every iteration that followed a pop or a
    // visit without leaves with an empty triangle loop, which a SIMD group still runs once. The order
    // of visits and tests per ray is the same.)
    // The `if` around each triangle loop: a driver that skips a branch no lane takes (Mesa 25's
    // lavapipe, GPUs) then leaves out the loop's one iteration where no lane of the group has a
    // triangle to test (nodes with inner children only, the ConferenceRoom's root); Mesa 22.3 runs it
    // either way (README "Speed").
    if (tri_group.y != 0u) {
        if (bvh_test_triangles(tri_group, rr, hit, any_hit)) {
            return true;
        }
    }
    if ((node_group.y & 0xff000000u) == 0u) {
        return hit.tri != INVALID_INDEX;  // no inner child of the root hit
    }
    // Each iteration starts with a node group that has children left (the root's, or one popped: only
    // groups with children left are pushed), so the visit needs no `if` (whose mask every assignment
    // in it would be blended with).
    for (uint step = 0u; step < MAX_TRAVERSAL_STEPS; ++step) {
        PROFILE_COUNT_GROUP(PROFILE_NODE_ITERATIONS);
        // Visit the next hit child of the current node group.
        PROFILE_COUNT(PROFILE_NODE_VISITS);
        uint hits_imask = node_group.y;
        uint child_offset = uint(findMSB(hits_imask));
        node_group.y &= ~(1u << child_offset);
        if ((node_group.y & 0xff000000u) != 0u) {
            if (sp == uint(BVH_STACK_SIZE)) {
                capped = true;
                return hit.tri != INVALID_INDEX;
            }
            stack[sp++] = bvh_stack_entry(node_group);
        }
        uint slot = (child_offset - 24u) ^ (oct_inv4 & 0xffu);
        uint relative = uint(bitCount(hits_imask & ~(0xffffffffu << slot)));
        uint node = node_group.x + relative;

        uint child_base, prim_base, imask;
        uint hitmask = bvh_intersect_node(node, rr.o, inv_d, rr.tmin, rr.tmax, oct_inv4, child_base, prim_base, imask);
        node_group = uvec2(child_base, (hitmask & 0xff000000u) | imask);
        tri_group = uvec2(prim_base, hitmask & 0x00ffffffu & ~bvh_skip_bits(prim_base, skip));
        if (tri_group.y != 0u) {
            if (bvh_test_triangles(tri_group, rr, hit, any_hit)) {
                return true;
            }
        }
        if ((node_group.y & 0xff000000u) == 0u) {
            if (sp == 0u) {
                return hit.tri != INVALID_INDEX;
            }
            node_group = bvh_stack_group(stack[--sp]);
        }
    }
    capped = true;
    return hit.tri != INVALID_INDEX;
}

#endif
