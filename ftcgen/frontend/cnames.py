"""Names a model ``name`` must not take, because of C and of what ftcgen emits (docs/c-api.md).

The data of the model-name rule in ``readers.model_name``: the C keywords, the
lowercase identifiers of the C99 standard library (functions, macros, types; C11
additions too), the standard headers' basenames, the prefixes C99 7.26 reserves
for future library use, and the first word of every suffix ftcgen appends to the
name (``SUFFIX_WORDS``; ``tests/codegen/test_names.py`` checks it against the
emitted files).
"""

from __future__ import annotations

import re

KEYWORDS = frozenset(
    # C99
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    # C23 (lowercase keywords) and the iso646.h / stdbool.h spellings
    "alignas alignof bool constexpr false nullptr static_assert thread_local true typeof typeof_unqual "
    "and and_eq bitand bitor compl not not_eq or or_eq xor xor_eq".split()
)

HEADERS = frozenset(
    "assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal stdarg stdbool "
    "stddef stdint stdio stdlib string tgmath time wchar wctype "  # C99
    "stdalign stdatomic stdnoreturn threads uchar "  # C11
    "semihost pil_data".split()  # ftcgen's own firmware harness headers (firmware/)
)

_MATH = (
    "acos asin atan atan2 cos sin tan acosh asinh atanh cosh sinh tanh exp exp2 expm1 frexp ilogb ldexp log "
    "log10 log1p log2 logb modf scalbn scalbln cbrt fabs hypot pow sqrt erf erfc lgamma tgamma ceil floor "
    "nearbyint rint lrint llrint round lround llround trunc fmod remainder remquo copysign nan nextafter "
    "nexttoward fdim fmax fmin fma"
).split()
_COMPLEX = (
    "cacos casin catan ccos csin ctan cacosh casinh catanh ccosh csinh ctanh cexp clog cabs cpow csqrt carg "
    "cimag conj cproj creal cerf cerfc cexp2 cexpm1 clog10 clog1p clog2 clgamma ctgamma"
).split()

LIBRARY = frozenset(
    [f + s for f in (*_MATH, *_COMPLEX) for s in ("", "f", "l")]
    + (
        "assert complex imaginary errno fenv_t fexcept_t feclearexcept fegetexceptflag feraiseexcept "
        "fesetexceptflag fetestexcept fegetround fesetround fegetenv feholdexcept fesetenv feupdateenv "
        "imaxdiv_t imaxabs imaxdiv lconv setlocale localeconv float_t double_t fpclassify signbit jmp_buf "
        "setjmp longjmp sig_atomic_t signal raise va_list va_start va_arg va_end va_copy ptrdiff_t size_t "
        "wchar_t offsetof max_align_t fpos_t remove rename tmpfile tmpnam fclose fflush fopen freopen setbuf "
        "setvbuf fprintf fscanf printf scanf snprintf sprintf sscanf vfprintf vfscanf vprintf vscanf vsnprintf "
        "vsprintf vsscanf fgetc fgets fputc fputs getc getchar gets putc putchar puts ungetc fread fwrite "
        "fgetpos fseek fsetpos ftell rewind clearerr feof ferror perror stdin stdout stderr div_t ldiv_t "
        "lldiv_t atof atoi atol atoll rand srand calloc free malloc realloc aligned_alloc abort atexit "
        "at_quick_exit quick_exit exit getenv system bsearch qsort abs labs llabs div ldiv lldiv mblen mbtowc "
        "wctomb mbstowcs wcstombs clock_t time_t tm clock difftime mktime time asctime ctime gmtime localtime "
        "timespec timespec_get mbstate_t wint_t fwprintf fwscanf swprintf swscanf vfwprintf vfwscanf vswprintf "
        "vswscanf vwprintf vwscanf wprintf wscanf fgetwc fgetws fputwc fputws fwide getwc getwchar putwc "
        "putwchar ungetwc wmemcpy wmemmove wmemcmp wmemchr wmemset btowc wctob mbsinit mbrlen mbrtowc wcrtomb "
        "mbsrtowcs wcsrtombs wctrans_t wctype_t iswalnum iswalpha iswblank iswcntrl iswdigit iswgraph iswlower "
        "iswprint iswpunct iswspace iswupper iswxdigit iswctype towctrans towlower towupper wctrans wctype "
        "char16_t char32_t mbrtoc16 c16rtomb mbrtoc32 c32rtomb noreturn alignas_t main"
    ).split()
)

# C99 7.26 (and C11 7.31) future library directions, as they apply to "<name>_..." and "<NAME>_...":
RESERVED_PREFIXES = (
    (re.compile(r"(is|to|str|mem|wcs)[a-z]"), "is, to, str, mem and wcs followed by a lowercase letter (ctype.h, string.h, stdlib.h, wchar.h)"),
    (re.compile(r"e[a-z0-9]"), "E followed by a digit or a letter (errno.h macros, as the upper-case prefix)"),
    (re.compile(r"fe_[a-z]"), "FE_ (fenv.h)"),
    (re.compile(r"fp_[a-z]"), "FP_ (math.h)"),
    (re.compile(r"lc_[a-z]"), "LC_ (locale.h)"),
    (re.compile(r"sig_?[a-z]"), "SIG and SIG_ followed by a letter (signal.h)"),
    (re.compile(r"(pri|scn)x"), "PRIX and SCNX (inttypes.h)"),
    (re.compile(r"u?int[a-z0-9_]*_t\Z"), "int..._t and uint..._t (stdint.h)"),
    (re.compile(r"(atomic|memory_order|cnd|mtx|thrd|tss)_[a-z]"), "atomic_, memory_order_, cnd_, mtx_, thrd_, tss_ (C11)"),
)

# The first word of every suffix appended to the name: "<name>_<word>..." (functions, types,
# tables, files) and "<NAME>_<WORD>..." (macros, include guards, Make variables), lowercase.
# A name with one of these as a `_`-separated segment could emit what a shorter name emits:
# model "a_set" would declare the type a_set_params, which model "a" declares as a function.
SUFFIX_WORDS = frozenset(
    # controller.h / .c: API, types, macros
    "n rate ok eparam einput s h real params derived ctrl default init set tick reference step status "
    "waiting "
    # controller.c: static tables and helpers
    "weight inv spow fast hurwitz kind finite normal derive copy ready check law anchor advance generators "
    "mulhi64 rot sine cosine "
    # controller: the estimator of sensors: (docs/mathematics.md, the estimator), its macro <NAME>_M and entry points
    "m estimator estimate reset count "
    # controller.disturbance (docs/disturbance.md): _disturbance, _reset_disturbance, _disturbance_update
    "disturbance "
    # sim plant (bench), Make fragment variables
    "sim dir srcs hdrs objs inc cppflags cflags ldlibs".split()
)
