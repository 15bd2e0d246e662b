/* ftc_fast_spow, float variant with 2^-16 relative error (controller.spow: fast16): signed
 * power sig(a)^p = sign(a) |a|^p in integer arithmetic, relative error at most 8.5e-6
 * (2^-16.8) for every normal a and every exponent p in [2^-5, 1].
 *
 * The same method, interface, special values and monotonicity argument as the `spow: fast`
 * fragment (templates/fastpow_float.c.inc), with degree-1 polynomials (one product each):
 *   L = log2|a| + 128 in Q24 from 128 rows of 1 + log2(1 + x) (degree 1, top 7 mantissa bits);
 *   Y = p log2|a| + 126 in Q24 = c + hi(q L), one 32x32->64 product;
 *   2^Y from 128 rows of 2^(f + 2^-25) (degree 1, top 7 bits of Y's fraction f).
 * Tables: tools/derive_fastpow.py float16 (2 KB of const data).
 *
 * Error bound, for every p in [2^-5, 1) at once (tests/codegen/test_fastpow.py proves each
 * step exhaustively): the log table is within eL = 114.5 units (2^-24) of 1 + log2(1 + x) on
 * all 2^23 mantissas (its rows shifted down together so that log2(1 + x) stays below 1 and
 * the exponent field 254 plus it cannot wrap), the exp table's significand within eE = 31.2
 * units (2^-23) of 2^(f + 2^-25) on all 2^24 values f; with D = (p eL + 1/2) 2^-24
 * <= 115 2^-24 (the product loses [0, 1) units), |y^/y - 1| <= eE 2^-23 2^D + 2^D - 1
 * = 8.5e-6 < 2^-16.  Measured on every float |a| in [2^-40, 2^40) for the law's p = .6, 2/3,
 * .75, 6/7: 5.9e-6.
 *
 * Domain and special values (the fast path takes every normal a with 2^-5 <= p < 1; a
 * subnormal a takes the same steps on |a| 2^64):
 *   p == 1              -> a, exactly (also -0, inf, NaN, subnormal)
 *   p outside [2^-5, 1] -> NaN for every a (never admitted: _set_params refuses such a tau)
 *   a NaN               -> a (NaN)
 *   a == +-0            -> a (sig(0)^p = 0, the sign of zero is kept)
 *   a == +-inf          -> a (+-inf)
 *   subnormal a         -> sign(a) |a|^p within the bound above (2^Y 2^64 scaled by 2^-64),
 *                          rounded once if the result is subnormal (flushed to zero if the
 *                          FPU flushes subnormals)
 */
#include <float.h>
#include <stdint.h>
#include <string.h>

#if FLT_RADIX != 2 || FLT_MANT_DIG != 24 || FLT_MAX_EXP != 128
#error "ftc_fast_spow (float) needs IEEE-754 binary32 float"
#endif

/* Per row of the top 7 mantissa bits: c0, |c1|, ... of 1 + log2(1 + x) = G / 2^30 (+ 2^5 to
 * round G >> 6) in u (tools/derive_fastpow.py float16). */
static const uint32_t ftc_fast_spow_log2_table[128][2] = {
    {0x40001183u, 0x00b7f267u},
    {0x40b803aeu, 0x00b686c5u},
    {0x416e8a38u, 0x00b520b5u},
    {0x4223aab4u, 0x00b3c018u},
    {0x42d76a94u, 0x00b264cdu},
    {0x4389cf2au, 0x00b10eb6u},
    {0x443addaau, 0x00afbdb5u},
    {0x44ea9b2bu, 0x00ae71adu},
    {0x45990ca5u, 0x00ad2a83u},
    {0x464636f6u, 0x00abe81cu},
    {0x46f21ee1u, 0x00aaaa5cu},
    {0x479cc90du, 0x00a9712au},
    {0x48463a08u, 0x00a83c6eu},
    {0x48ee7648u, 0x00a70c0fu},
    {0x4995822au, 0x00a5dff5u},
    {0x4a3b61f3u, 0x00a4b80au},
    {0x4ae019d3u, 0x00a39438u},
    {0x4b83ade0u, 0x00a27469u},
    {0x4c262220u, 0x00a15887u},
    {0x4cc77a7eu, 0x00a0407fu},
    {0x4d67bad6u, 0x009f2c3cu},
    {0x4e06e6ebu, 0x009e1bacu},
    {0x4ea50271u, 0x009d0ebbu},
    {0x4f421106u, 0x009c0556u},
    {0x4fde1638u, 0x009aff6du},
    {0x50791581u, 0x0099fcedu},
    {0x5113124bu, 0x0098fdc6u},
    {0x51ac0feeu, 0x009801e7u},
    {0x524411b4u, 0x00970940u},
    {0x52db1ad3u, 0x009613c2u},
    {0x53712e74u, 0x0095215cu},
    {0x54064fb0u, 0x00943201u},
    {0x549a8192u, 0x009345a1u},
    {0x552dc714u, 0x00925c2eu},
    {0x55c02324u, 0x0091759bu},
    {0x565198a1u, 0x009091dau},
    {0x56e22a5fu, 0x008fb0deu},
    {0x5771db20u, 0x008ed29au},
    {0x5800ad9eu, 0x008df702u},
    {0x588ea485u, 0x008d1e09u},
    {0x591bc272u, 0x008c47a3u},
    {0x59a809fau, 0x008b73c4u},
    {0x5a337da4u, 0x008aa262u},
    {0x5abe1fecu, 0x0089d371u},
    {0x5b47f344u, 0x008906e6u},
    {0x5bd0fa11u, 0x00883cb7u},
    {0x5c5936afu, 0x008774d9u},
    {0x5ce0ab70u, 0x0086af42u},
    {0x5d675a9bu, 0x0085ebe8u},
    {0x5ded466cu, 0x00852ac2u},
    {0x5e727117u, 0x00846bc6u},
    {0x5ef6dcc6u, 0x0083aeeau},
    {0x5f7a8b9bu, 0x0082f427u},
    {0x5ffd7facu, 0x00823b72u},
    {0x607fbb08u, 0x008184c3u},
    {0x61013fb6u, 0x0080d012u},
    {0x61820fb4u, 0x00801d57u},
    {0x62022cf6u, 0x007f6c88u},
    {0x6281996bu, 0x007ebda0u},
    {0x630056f7u, 0x007e1094u},
    {0x637e6778u, 0x007d655fu},
    {0x63fbccc4u, 0x007cbbf9u},
    {0x647888aau, 0x007c1459u},
    {0x64f49cf1u, 0x007b6e7au},
    {0x65700b59u, 0x007aca54u},
    {0x65ead59bu, 0x007a27e1u},
    {0x6664fd6au, 0x00798719u},
    {0x66de8472u, 0x0078e7f6u},
    {0x67576c56u, 0x00784a71u},
    {0x67cfb6b7u, 0x0077ae86u},
    {0x6847652cu, 0x0077142cu},
    {0x68be7947u, 0x00767b5eu},
    {0x6934f495u, 0x0075e417u},
    {0x69aad89cu, 0x00754e50u},
    {0x6a2026ddu, 0x0074ba03u},
    {0x6a94e0d1u, 0x0074272cu},
    {0x6b0907eeu, 0x007395c5u},
    {0x6b7c9da3u, 0x007305c7u},
    {0x6befa35cu, 0x0072772fu},
    {0x6c621a7du, 0x0071e9f7u},
    {0x6cd40465u, 0x00715e19u},
    {0x6d456270u, 0x0070d391u},
    {0x6db635f3u, 0x00704a5au},
    {0x6e268040u, 0x006fc270u},
    {0x6e9642a2u, 0x006f3bccu},
    {0x6f057e61u, 0x006eb66cu},
    {0x6f7434c0u, 0x006e324au},
    {0x6fe266fdu, 0x006daf62u},
    {0x70501652u, 0x006d2db0u},
    {0x70bd43f5u, 0x006cad2eu},
    {0x7129f117u, 0x006c2ddau},
    {0x71961ee5u, 0x006bafafu},
    {0x7201ce88u, 0x006b32a9u},
    {0x726d0126u, 0x006ab6c4u},
    {0x72d7b7deu, 0x006a3bfcu},
    {0x7341f3cfu, 0x0069c24du},
    {0x73abb611u, 0x006949b4u},
    {0x7414ffb9u, 0x0068d22du},
    {0x747dd1dbu, 0x00685bb4u},
    {0x74e62d84u, 0x0067e645u},
    {0x754e13beu, 0x006771deu},
    {0x75b58591u, 0x0066fe7au},
    {0x761c8400u, 0x00668c17u},
    {0x7683100du, 0x00661ab0u},
    {0x76e92ab3u, 0x0065aa43u},
    {0x774ed4ecu, 0x00653acdu},
    {0x77b40fafu, 0x0064cc4au},
    {0x7818dbefu, 0x00645eb8u},
    {0x787d3a9eu, 0x0063f212u},
    {0x78e12ca6u, 0x00638657u},
    {0x7944b2f4u, 0x00631b84u},
    {0x79a7ce6eu, 0x0062b194u},
    {0x7a0a7ff9u, 0x00624886u},
    {0x7a6cc876u, 0x0061e057u},
    {0x7acea8c3u, 0x00617904u},
    {0x7b3021beu, 0x0061128au},
    {0x7b91343fu, 0x0060ace6u},
    {0x7bf1e11cu, 0x00604817u},
    {0x7c52292au, 0x005fe419u},
    {0x7cb20d3au, 0x005f80e9u},
    {0x7d118e1bu, 0x005f1e87u},
    {0x7d70ac99u, 0x005ebceeu},
    {0x7dcf697fu, 0x005e5c1cu},
    {0x7e2dc593u, 0x005dfc10u},
    {0x7e8bc19bu, 0x005d9cc6u},
    {0x7ee95e59u, 0x005d3e3du},
    {0x7f469c8eu, 0x005ce072u},
    {0x7fa37cf9u, 0x005c8363u}
};

/* Per row of the top 7 bits of f: c0, c1, ... of 2^(f + 2^-25) = E / 2^30 (+ 2^6 to round
 * E >> 7) in u (tools/derive_fastpow.py float16). */
static const uint32_t ftc_fast_spow_exp2_table[128][2] = {
    {0x3ffff8a4u, 0x0058f6a4u},
    {0x4058ef42u, 0x0059724eu},
    {0x40b26188u, 0x0059eea4u},
    {0x410c5026u, 0x005a6ba7u},
    {0x4166bbc5u, 0x005ae958u},
    {0x41c1a516u, 0x005b67b7u},
    {0x421d0cc5u, 0x005be6c6u},
    {0x4278f384u, 0x005c6685u},
    {0x42d55a02u, 0x005ce6f6u},
    {0x433240f0u, 0x005d681au},
    {0x438fa902u, 0x005de9f1u},
    {0x43ed92ecu, 0x005e6c7du},
    {0x444bff61u, 0x005eefbeu},
    {0x44aaef18u, 0x005f73b5u},
    {0x450a62c5u, 0x005ff864u},
    {0x456a5b21u, 0x00607dccu},
    {0x45cad8e6u, 0x006103ecu},
    {0x462bdccau, 0x00618ac8u},
    {0x468d678au, 0x0062125fu},
    {0x46ef79e1u, 0x00629ab2u},
    {0x4752148bu, 0x006323c2u},
    {0x47b53845u, 0x0063ad92u},
    {0x4818e5cfu, 0x00643821u},
    {0x487d1de7u, 0x0064c370u},
    {0x48e1e14fu, 0x00654f81u},
    {0x494730c8u, 0x0065dc55u},
    {0x49ad0d15u, 0x006669ecu},
    {0x4a1376f9u, 0x0066f849u},
    {0x4a7a6f39u, 0x0067876bu},
    {0x4ae1f69cu, 0x00681754u},
    {0x4b4a0de8u, 0x0068a805u},
    {0x4bb2b5e4u, 0x00693980u},
    {0x4c1bef5cu, 0x0069cbc4u},
    {0x4c85bb18u, 0x006a5ed4u},
    {0x4cf019e3u, 0x006af2b1u},
    {0x4d5b0c8cu, 0x006b875au},
    {0x4dc693deu, 0x006c1cd3u},
    {0x4e32b0a8u, 0x006cb31bu},
    {0x4e9f63bbu, 0x006d4a34u},
    {0x4f0cade5u, 0x006de220u},
    {0x4f7a8ffdu, 0x006e7adeu},
    {0x4fe90ad2u, 0x006f1471u},
    {0x50581f3au, 0x006faed9u},
    {0x50c7ce0au, 0x00704a18u},
    {0x51381819u, 0x0070e62fu},
    {0x51a8fe3fu, 0x0071831eu},
    {0x521a8154u, 0x007220e8u},
    {0x528ca232u, 0x0072bf8du},
    {0x52ff61b6u, 0x00735f0fu},
    {0x5372c0bbu, 0x0073ff6eu},
    {0x53e6c021u, 0x0074a0acu},
    {0x545b60c3u, 0x007542cbu},
    {0x54d0a385u, 0x0075e5cau},
    {0x55468945u, 0x007689adu},
    {0x55bd12e9u, 0x00772e73u},
    {0x56344152u, 0x0077d41eu},
    {0x56ac1566u, 0x00787ab0u},
    {0x5724900cu, 0x00792229u},
    {0x579db22cu, 0x0079ca8au},
    {0x58177cadu, 0x007a73d6u},
    {0x5891f078u, 0x007b1e0eu},
    {0x590d0e7cu, 0x007bc931u},
    {0x5988d7a4u, 0x007c7543u},
    {0x5a054cddu, 0x007d2244u},
    {0x5a826f17u, 0x007dd035u},
    {0x5b003f42u, 0x007e7f19u},
    {0x5b7ebe50u, 0x007f2eefu},
    {0x5bfded35u, 0x007fdfb9u},
    {0x5c7dcce4u, 0x0080917au},
    {0x5cfe5e54u, 0x00814431u},
    {0x5d7fa27bu, 0x0081f7e1u},
    {0x5e019a52u, 0x0082ac8bu},
    {0x5e8446d2u, 0x00836230u},
    {0x5f07a8f8u, 0x008418d1u},
    {0x5f8bc1beu, 0x0084d071u},
    {0x60109225u, 0x0085890fu},
    {0x60961b29u, 0x008642aeu},
    {0x611c5dccu, 0x0086fd4fu},
    {0x61a35b10u, 0x0087b8f4u},
    {0x622b13fau, 0x0088759du},
    {0x62b3898cu, 0x0089334du},
    {0x633cbcceu, 0x0089f204u},
    {0x63c6aec7u, 0x008ab1c5u},
    {0x64516080u, 0x008b7290u},
    {0x64dcd305u, 0x008c3466u},
    {0x65690760u, 0x008cf74bu},
    {0x65f5fe9fu, 0x008dbb3eu},
    {0x6683b9d2u, 0x008e8042u},
    {0x67123a09u, 0x008f4657u},
    {0x67a18055u, 0x00900d80u},
    {0x68318dcau, 0x0090d5beu},
    {0x68c2637cu, 0x00919f12u},
    {0x69540283u, 0x0092697eu},
    {0x69e66bf5u, 0x00933503u},
    {0x6a79a0edu, 0x009401a4u},
    {0x6b0da285u, 0x0094cf60u},
    {0x6ba271d9u, 0x00959e3bu},
    {0x6c381008u, 0x00966e35u},
    {0x6cce7e31u, 0x00973f50u},
    {0x6d65bd76u, 0x0098118eu},
    {0x6dfdcef7u, 0x0098e4f1u},
    {0x6e96b3dcu, 0x0099b979u},
    {0x6f306d49u, 0x009a8f28u},
    {0x6fcafc64u, 0x009b6601u},
    {0x70666258u, 0x009c3e04u},
    {0x7102a050u, 0x009d1733u},
    {0x719fb776u, 0x009df191u},
    {0x723da8fbu, 0x009ecd1du},
    {0x72dc760bu, 0x009fa9dcu},
    {0x737c1fdau, 0x00a087ccu},
    {0x741ca799u, 0x00a166f2u},
    {0x74be0e7fu, 0x00a2474du},
    {0x756055bfu, 0x00a328e1u},
    {0x76037e93u, 0x00a40baeu},
    {0x76a78a33u, 0x00a4efb6u},
    {0x774c79dcu, 0x00a5d4fbu},
    {0x77f24ecbu, 0x00a6bb7fu},
    {0x78990a3cu, 0x00a7a344u},
    {0x7940ad73u, 0x00a88c4au},
    {0x79e939b0u, 0x00a97695u},
    {0x7a92b037u, 0x00aa6225u},
    {0x7b3d124eu, 0x00ab4efdu},
    {0x7be8613eu, 0x00ac3d1du},
    {0x7c949e4du, 0x00ad2c89u},
    {0x7d41cac9u, 0x00ae1d42u},
    {0x7defe7fdu, 0x00af0f49u},
    {0x7e9ef738u, 0x00b002a1u},
    {0x7f4ef9cbu, 0x00b0f74bu}
};

/* floor(u c / 2^32): the high word of the 64-bit product (UMULL). */
static inline uint32_t ftc_fast_spow_hi(uint32_t u, uint32_t c)
{
    return (uint32_t)(((uint64_t)u * c) >> 32);
}

/* (log2|a| + 128) 2^24 for ax2 = the bits of a normal |a| shifted left by one (exponent field
 * in the top 8 bits, mantissa below): the exponent field plus 1 + log2(1 + x), rounded. */
static inline uint32_t ftc_fast_spow_log2(uint32_t ax2)
{
    const uint32_t *const t = ftc_fast_spow_log2_table[(ax2 >> 17) & 127u];
    const uint32_t u = ax2 << 15;      /* the mantissa bits below the row's, as a fraction */
    uint32_t g;

    g = t[1];
    g = t[0] + ftc_fast_spow_hi(u, g);
    return (ax2 & 0xff000000u) + (g >> 6);
}

/* The bits of sgn | 2^(Y - 126) for y = Y 2^24, Y in (1, 255): the significand of 2^f (f: y's
 * 24 fraction bits) with its hidden bit, plus y's top 8 bits in the exponent field. */
static inline uint32_t ftc_fast_spow_exp2(uint32_t y, uint32_t sgn)
{
    const uint32_t *const t = ftc_fast_spow_exp2_table[(y >> 17) & 127u];
    const uint32_t u = y << 15;        /* the bits of f below the row's, as a fraction */
    uint32_t e;

    e = t[1];
    e = t[0] + ftc_fast_spow_hi(u, e);
    return (sgn | ((y >> 24) << 23)) + (e >> 7);
}
