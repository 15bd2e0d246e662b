/* ftc_fast_spow, float variant (controller.spow: fast): signed power sig(a)^p = sign(a) |a|^p
 * in integer arithmetic, at most 2.03 ulp from the exact value for every normal a and every
 * exponent p in [2^-5, 1].
 *
 * Interface: an exponent is prepared once (ftc_fast_spow_prepare: q = p 2^32 and
 * c = 126 2^24 - p 2^31, both exact integers, and lim, the bound of the fast path), then
 * ftc_fast_spow_prepared(a, q, c, lim) is sig(a)^p.  A controller prepares its exponents when
 * a parameter set is accepted, so a step neither converts p nor tests it.
 *
 * Method: |a|^p = 2^Y, Y = p log2|a|, all in unsigned fixed point (no floating-point
 * operation at all on the fast path, so no compiler flag can change a bit of it):
 *   L = log2|a| + 128 in Q24 (24 fraction bits): the exponent field of a plus 1 + log2(1 + x),
 *       x = the 23 mantissa bits m / 2^23; the top 7 bits of m pick one of 128 rows, and
 *       1 + log2(1 + x) = G / 2^30 by a degree-2 integer polynomial in u, the other 16 bits
 *       read as a fraction (Horner with the high words of 32x32->64 unsigned products;
 *       log2(1 + x)'s Taylor terms alternate in sign, so the table holds magnitudes and every
 *       intermediate is a non-negative uint32).  G >> 6 rounds to Q24.
 *   Y = p log2|a| + 126 in Q24 = c + hi(q L): one 32x32->64 product (UMULL on Cortex-M4),
 *       whose high word is p (log2|a| + 128) 2^24 truncated; c holds -128 p and the 126 of the
 *       exponent bias, exactly (q = p 2^32 is an integer multiple of 16 for p >= 2^-5).
 *   2^Y: Y's top 8 bits are the result's exponent field less 1, its 24 fraction bits f pick
 *       one of 64 rows, and 2^f = E / 2^30 by a degree-2 integer polynomial (all terms
 *       positive) fitted to 2^(f + 2^-25), which re-centres the truncation of the product;
 *       E >> 7 is the rounded significand with its hidden bit, which the exponent field is
 *       added to (a carry into the exponent is 2^f rounded up to 2), and a's sign bit is set.
 * Tables: tools/derive_fastpow.py float (3 KB of const data, rows padded to 4 words).  No
 * libm, no division, no floating-point arithmetic except in ftc_fast_spow_prepare (p 2^32,
 * exact) and for a subnormal a (an integer conversion and a scaling by 2^-64); shifts only
 * of unsigned values; no global mutable state.  Needs IEEE-754 binary32 float.
 *
 * Error bound, for every p in [2^-5, 1) at once (tests/codegen/test_fastpow.py proves each
 * step exhaustively): the log table's Q24 value is within eL = 0.639 units (2^-24) of
 * 1 + log2(1 + x) for every one of the 2^23 mantissas, and the exp table's significand
 * within eE = 0.616 units (2^-23) of 2^(f + 2^-25) for every one of the 2^24 values f.  The
 * product's high word loses [0, 1) units, so the computed Y^ satisfies
 * |Y^ + 2^-25 - p log2|a|| <= (p eL + 1/2) 2^-24 <= D = 1.139 2^-24; the result
 * y^ = 2^n (1 + M 2^-23) is within eE 2^(n-23) of 2^(Y^ + 2^-25), which is within
 * y (2^D - 1) of y = |a|^p; n is at most one above y's binade, so
 * |y^ - y| <= 2 eE + 2^24 (2^D - 1) = 2.03 ulp of y (relative 1.2e-7), i.e. at most 2 ulp
 * from the correctly rounded result.  Measured on every float
 * |a| in [2^-40, 2^40): 1.27 ulp for the law's p = .6, 2/3, .75, 6/7, 1.29 for p = .1, .5, .9
 * (at most 1 ulp from the correctly rounded result).
 * Monotone in |a| by construction: each table is non-decreasing over all its inputs (and into
 * the next binade), the product and the sums are non-decreasing, and the result's bits are a
 * non-decreasing function of Y.  Odd bit for bit: the sign is set last.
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
 * round G >> 6) in u (tools/derive_fastpow.py float). */
static const uint32_t ftc_fast_spow_log2_table[128][4] = {
    {0x40000028u, 0x00b8a9b2u, 0x0000b73bu, 0u},
    {0x40b7f2aeu, 0x00b73b3du, 0x0000b46au, 0u},
    {0x416e7990u, 0x00b5d26cu, 0x0000b1a9u, 0u},
    {0x42239a62u, 0x00b46f1du, 0x0000aef7u, 0u},
    {0x42d75a96u, 0x00b31130u, 0x0000ac56u, 0u},
    {0x4389bf7eu, 0x00b1b887u, 0x0000a9c3u, 0u},
    {0x443ace4fu, 0x00b06502u, 0x0000a740u, 0u},
    {0x44ea8c1eu, 0x00af1684u, 0x0000a4cau, 0u},
    {0x4598fde5u, 0x00adccf2u, 0x0000a262u, 0u},
    {0x46462882u, 0x00ac8830u, 0x0000a008u, 0u},
    {0x46f210b6u, 0x00ab4822u, 0x00009dbau, 0u},
    {0x479cbb2au, 0x00aa0cb0u, 0x00009b79u, 0u},
    {0x48462c6du, 0x00a8d5beu, 0x00009945u, 0u},
    {0x48ee68f2u, 0x00a7a336u, 0x0000971cu, 0u},
    {0x49957517u, 0x00a67500u, 0x000094ffu, 0u},
    {0x4a3b5522u, 0x00a54b03u, 0x000092edu, 0u},
    {0x4ae00d43u, 0x00a42529u, 0x000090e7u, 0u},
    {0x4b83a190u, 0x00a3035eu, 0x00008eeau, 0u},
    {0x4c26160eu, 0x00a1e58au, 0x00008cf9u, 0u},
    {0x4cc76ea9u, 0x00a0cb9au, 0x00008b11u, 0u},
    {0x4d67af3cu, 0x009fb579u, 0x00008933u, 0u},
    {0x4e06db8cu, 0x009ea314u, 0x0000875fu, 0u},
    {0x4ea4f74bu, 0x009d9458u, 0x00008594u, 0u},
    {0x4f420619u, 0x009c8931u, 0x000083d2u, 0u},
    {0x4fde0b81u, 0x009b818fu, 0x00008219u, 0u},
    {0x50790b00u, 0x009a7d5eu, 0x00008068u, 0u},
    {0x511307ffu, 0x00997c8fu, 0x00007ec0u, 0u},
    {0x51ac05d7u, 0x00987f10u, 0x00007d20u, 0u},
    {0x524407cfu, 0x009784d1u, 0x00007b88u, 0u},
    {0x52db1121u, 0x00968dc2u, 0x000079f8u, 0u},
    {0x537124f3u, 0x009599d3u, 0x0000786fu, 0u},
    {0x54064660u, 0x0094a8f6u, 0x000076eeu, 0u},
    {0x549a7870u, 0x0093bb1cu, 0x00007573u, 0u},
    {0x552dbe20u, 0x0092d036u, 0x00007400u, 0u},
    {0x55c01a5eu, 0x0091e837u, 0x00007294u, 0u},
    {0x56519008u, 0x00910310u, 0x0000712eu, 0u},
    {0x56e221f1u, 0x009020b5u, 0x00006fcfu, 0u},
    {0x5771d2deu, 0x008f4118u, 0x00006e76u, 0u},
    {0x5800a587u, 0x008e642cu, 0x00006d23u, 0u},
    {0x588e9c97u, 0x008d89e6u, 0x00006bd7u, 0u},
    {0x591bbaadu, 0x008cb239u, 0x00006a90u, 0u},
    {0x59a8025cu, 0x008bdd1au, 0x0000694fu, 0u},
    {0x5a33762eu, 0x008b0a7cu, 0x00006814u, 0u},
    {0x5abe189du, 0x008a3a55u, 0x000066deu, 0u},
    {0x5b47ec1bu, 0x00896c9au, 0x000065aeu, 0u},
    {0x5bd0f30du, 0x0088a13fu, 0x00006482u, 0u},
    {0x5c592fd0u, 0x0087d83bu, 0x0000635cu, 0u},
    {0x5ce0a4b5u, 0x00871183u, 0x0000623bu, 0u},
    {0x5d675403u, 0x00864d0du, 0x0000611fu, 0u},
    {0x5ded3ff7u, 0x00858ad0u, 0x00006008u, 0u},
    {0x5e726ac5u, 0x0084cac1u, 0x00005ef5u, 0u},
    {0x5ef6d696u, 0x00840cd7u, 0x00005de7u, 0u},
    {0x5f7a858bu, 0x0083510au, 0x00005cddu, 0u},
    {0x5ffd79beu, 0x0082974fu, 0x00005bd8u, 0u},
    {0x607fb53au, 0x0081dfa0u, 0x00005ad7u, 0u},
    {0x61013a08u, 0x008129f2u, 0x000059dau, 0u},
    {0x61820a24u, 0x0080763eu, 0x000058e2u, 0u},
    {0x62022785u, 0x007fc47bu, 0x000057edu, 0u},
    {0x62819418u, 0x007f14a1u, 0x000056fcu, 0u},
    {0x630051c1u, 0x007e66a9u, 0x0000560fu, 0u},
    {0x637e6260u, 0x007dba8au, 0x00005526u, 0u},
    {0x63fbc7c9u, 0x007d103eu, 0x00005441u, 0u},
    {0x647883cbu, 0x007c67bdu, 0x0000535fu, 0u},
    {0x64f4982du, 0x007bc100u, 0x00005281u, 0u},
    {0x657006b1u, 0x007b1bffu, 0x000051a6u, 0u},
    {0x65ead10eu, 0x007a78b3u, 0x000050ceu, 0u},
    {0x6664f8f8u, 0x0079d717u, 0x00004ffau, 0u},
    {0x66de8019u, 0x00793723u, 0x00004f29u, 0u},
    {0x67576818u, 0x007898d1u, 0x00004e5cu, 0u},
    {0x67cfb291u, 0x0077fc1bu, 0x00004d91u, 0u},
    {0x6847611fu, 0x007760f9u, 0x00004cc9u, 0u},
    {0x68be7554u, 0x0076c767u, 0x00004c05u, 0u},
    {0x6934f0bau, 0x00762f5eu, 0x00004b43u, 0u},
    {0x69aad4d8u, 0x007598d8u, 0x00004a84u, 0u},
    {0x6a202330u, 0x007503d0u, 0x000049c8u, 0u},
    {0x6a94dd3bu, 0x0074703fu, 0x0000490fu, 0u},
    {0x6b090470u, 0x0073de21u, 0x00004859u, 0u},
    {0x6b7c9a3bu, 0x00734d70u, 0x000047a5u, 0u},
    {0x6befa00au, 0x0072be27u, 0x000046f4u, 0u},
    {0x6c621741u, 0x0072303fu, 0x00004645u, 0u},
    {0x6cd4013eu, 0x0071a3b6u, 0x00004599u, 0u},
    {0x6d455f5eu, 0x00711884u, 0x000044efu, 0u},
    {0x6db632f7u, 0x00708ea6u, 0x00004448u, 0u},
    {0x6e267d58u, 0x00700616u, 0x000043a3u, 0u},
    {0x6e963fcfu, 0x006f7ed0u, 0x00004301u, 0u},
    {0x6f057ba1u, 0x006ef8d0u, 0x00004260u, 0u},
    {0x6f743214u, 0x006e740fu, 0x000041c2u, 0u},
    {0x6fe26464u, 0x006df08cu, 0x00004126u, 0u},
    {0x705013ceu, 0x006d6e3fu, 0x0000408du, 0u},
    {0x70bd4184u, 0x006ced26u, 0x00003ff5u, 0u},
    {0x7129eeb8u, 0x006c6d3du, 0x00003f5fu, 0u},
    {0x71961c98u, 0x006bee7eu, 0x00003eccu, 0u},
    {0x7201cc4du, 0x006b70e7u, 0x00003e3au, 0u},
    {0x726cfefdu, 0x006af472u, 0x00003dabu, 0u},
    {0x72d7b5c7u, 0x006a791cu, 0x00003d1du, 0u},
    {0x7341f1c9u, 0x0069fee2u, 0x00003c92u, 0u},
    {0x73abb41cu, 0x006985bfu, 0x00003c08u, 0u},
    {0x7414fdd6u, 0x00690db0u, 0x00003b80u, 0u},
    {0x747dd009u, 0x006896b0u, 0x00003afau, 0u},
    {0x74e62bc2u, 0x006820bdu, 0x00003a75u, 0u},
    {0x754e120cu, 0x0067abd3u, 0x000039f2u, 0u},
    {0x75b583f0u, 0x006737eeu, 0x00003972u, 0u},
    {0x761c826fu, 0x0066c50bu, 0x000038f2u, 0u},
    {0x76830e8bu, 0x00665327u, 0x00003875u, 0u},
    {0x76e92940u, 0x0065e23eu, 0x000037f8u, 0u},
    {0x774ed389u, 0x0065724eu, 0x0000377eu, 0u},
    {0x77b40e5bu, 0x00650352u, 0x00003705u, 0u},
    {0x7818daabu, 0x00649548u, 0x0000368eu, 0u},
    {0x787d3967u, 0x0064282du, 0x00003618u, 0u},
    {0x78e12b7eu, 0x0063bbfdu, 0x000035a3u, 0u},
    {0x7944b1dbu, 0x006350b6u, 0x00003531u, 0u},
    {0x79a7cd63u, 0x0062e655u, 0x000034bfu, 0u},
    {0x7a0a7efcu, 0x00627cd7u, 0x0000344fu, 0u},
    {0x7a6cc786u, 0x0062143au, 0x000033e0u, 0u},
    {0x7acea7e2u, 0x0061ac79u, 0x00003373u, 0u},
    {0x7b3020eau, 0x00614593u, 0x00003307u, 0u},
    {0x7b913377u, 0x0060df85u, 0x0000329cu, 0u},
    {0x7bf1e062u, 0x00607a4cu, 0x00003233u, 0u},
    {0x7c52287du, 0x006015e6u, 0x000031cbu, 0u},
    {0x7cb20c9au, 0x005fb250u, 0x00003164u, 0u},
    {0x7d118d88u, 0x005f4f87u, 0x000030ffu, 0u},
    {0x7d70ac13u, 0x005eed8au, 0x0000309au, 0u},
    {0x7dcf6904u, 0x005e8c56u, 0x00003037u, 0u},
    {0x7e2dc525u, 0x005e2be7u, 0x00002fd5u, 0u},
    {0x7e8bc138u, 0x005dcc3du, 0x00002f74u, 0u},
    {0x7ee95e03u, 0x005d6d54u, 0x00002f15u, 0u},
    {0x7f469c44u, 0x005d0f2au, 0x00002eb6u, 0u},
    {0x7fa37cbau, 0x005cb1beu, 0x00002e59u, 0u}
};

/* Per row of the top 6 bits of f: c0, c1, ... of 2^(f + 2^-25) = E / 2^30 (+ 2^6 to round
 * E >> 7) in u (tools/derive_fastpow.py float). */
static const uint32_t ftc_fast_spow_exp2_table[64][4] = {
    {0x4000005eu, 0x00b17198u, 0x0000f754u, 0u},
    {0x40b26959u, 0x00b3603fu, 0x0000fa05u, 0u},
    {0x4166c3abu, 0x00b55449u, 0x0000fcbeu, 0u},
    {0x421d14c1u, 0x00b74dc5u, 0x0000ff7fu, 0u},
    {0x42d56213u, 0x00b94cc2u, 0x00010247u, 0u},
    {0x438fb12bu, 0x00bb514fu, 0x00010517u, 0u},
    {0x444c07a1u, 0x00bd5b7cu, 0x000107efu, 0u},
    {0x450a6b1bu, 0x00bf6b59u, 0x00010acfu, 0u},
    {0x45cae152u, 0x00c180f6u, 0x00010db7u, 0u},
    {0x468d700fu, 0x00c39c62u, 0x000110a6u, 0u},
    {0x47521d27u, 0x00c5bdaeu, 0x0001139fu, 0u},
    {0x4818ee83u, 0x00c7e4eau, 0x0001169fu, 0u},
    {0x48e1ea1cu, 0x00ca1226u, 0x000119a8u, 0u},
    {0x49ad15fau, 0x00cc4574u, 0x00011cb9u, 0u},
    {0x4a7a7838u, 0x00ce7ee4u, 0x00011fd2u, 0u},
    {0x4b4a16ffu, 0x00d0be88u, 0x000122f5u, 0u},
    {0x4c1bf88du, 0x00d30470u, 0x00012620u, 0u},
    {0x4cf0232du, 0x00d550afu, 0x00012954u, 0u},
    {0x4dc69d41u, 0x00d7a355u, 0x00012c91u, 0u},
    {0x4e9f6d39u, 0x00d9fc75u, 0x00012fd6u, 0u},
    {0x4f7a9996u, 0x00dc5c21u, 0x00013325u, 0u},
    {0x505828eeu, 0x00dec26au, 0x0001367eu, 0u},
    {0x513821e8u, 0x00e12f64u, 0x000139dfu, 0u},
    {0x521a8b3du, 0x00e3a322u, 0x00013d4au, 0u},
    {0x52ff6bbbu, 0x00e61db5u, 0x000140bfu, 0u},
    {0x53e6ca41u, 0x00e89f31u, 0x0001443du, 0u},
    {0x54d0adc2u, 0x00eb27a9u, 0x000147c5u, 0u},
    {0x55bd1d43u, 0x00edb731u, 0x00014b56u, 0u},
    {0x56ac1fddu, 0x00f04dddu, 0x00014ef2u, 0u},
    {0x579dbcc0u, 0x00f2ebbfu, 0x00015298u, 0u},
    {0x5891fb2au, 0x00f590edu, 0x00015648u, 0u},
    {0x5988e273u, 0x00f83d7bu, 0x00015a02u, 0u},
    {0x5a827a05u, 0x00faf17du, 0x00015dc6u, 0u},
    {0x5b7ec95cu, 0x00fdad09u, 0x00016195u, 0u},
    {0x5c7dd80fu, 0x01007032u, 0x0001656fu, 0u},
    {0x5d7fadc5u, 0x01033b0fu, 0x00016953u, 0u},
    {0x5e84523cu, 0x01060db4u, 0x00016d43u, 0u},
    {0x5f8bcd48u, 0x0108e838u, 0x0001713du, 0u},
    {0x609626d3u, 0x010bcab0u, 0x00017542u, 0u},
    {0x61a366dbu, 0x010eb533u, 0x00017953u, 0u},
    {0x62b39577u, 0x0111a7d7u, 0x00017d6fu, 0u},
    {0x63c6bad3u, 0x0114a2b3u, 0x00018196u, 0u},
    {0x64dcdf32u, 0x0117a5ddu, 0x000185c9u, 0u},
    {0x65f60af0u, 0x011ab16du, 0x00018a07u, 0u},
    {0x6712467bu, 0x011dc57au, 0x00018e52u, 0u},
    {0x68319a5eu, 0x0120e21cu, 0x000192a8u, 0u},
    {0x69540f3au, 0x0124076bu, 0x0001970bu, 0u},
    {0x6a79adc8u, 0x0127357fu, 0x00019b79u, 0u},
    {0x6ba27ed8u, 0x012a6c70u, 0x00019ff4u, 0u},
    {0x6cce8b54u, 0x012dac57u, 0x0001a47cu, 0u},
    {0x6dfddc3fu, 0x0130f54du, 0x0001a910u, 0u},
    {0x6f307ab5u, 0x0134476bu, 0x0001adb1u, 0u},
    {0x70666feau, 0x0137a2ccu, 0x0001b25fu, 0u},
    {0x719fc52eu, 0x013b0788u, 0x0001b71au, 0u},
    {0x72dc83e9u, 0x013e75b9u, 0x0001bbe2u, 0u},
    {0x741cb59eu, 0x0141ed7bu, 0x0001c0b7u, 0u},
    {0x756063eau, 0x01456ee8u, 0x0001c59au, 0u},
    {0x76a79886u, 0x0148fa1au, 0x0001ca8bu, 0u},
    {0x77f25d46u, 0x014c8f2du, 0x0001cf89u, 0u},
    {0x7940bc16u, 0x01502e3du, 0x0001d495u, 0u},
    {0x7a92bf04u, 0x0153d765u, 0x0001d9afu, 0u},
    {0x7be87033u, 0x01578ac1u, 0x0001ded8u, 0u},
    {0x7d41d9e7u, 0x015b486fu, 0x0001e40fu, 0u},
    {0x7e9f0681u, 0x015f108au, 0x0001e954u, 0u}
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

    g = t[2];
    g = t[1] - ftc_fast_spow_hi(u, g);
    g = t[0] + ftc_fast_spow_hi(u, g);
    return (ax2 & 0xff000000u) + (g >> 6);
}

/* The bits of sgn | 2^(Y - 126) for y = Y 2^24, Y in (1, 255): the significand of 2^f (f: y's
 * 24 fraction bits) with its hidden bit, plus y's top 8 bits in the exponent field. */
static inline uint32_t ftc_fast_spow_exp2(uint32_t y, uint32_t sgn)
{
    const uint32_t *const t = ftc_fast_spow_exp2_table[(y >> 18) & 63u];
    const uint32_t u = y << 14;        /* the bits of f below the row's, as a fraction */
    uint32_t e;

    e = t[2];
    e = t[1] + ftc_fast_spow_hi(u, e);
    e = t[0] + ftc_fast_spow_hi(u, e);
    return (sgn | ((y >> 24) << 23)) + (e >> 7);
}
