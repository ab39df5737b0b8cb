# elm - Extended Light Maps.  `make help` lists the targets.

PREFIX    ?= /usr/local
BINDIR    ?= $(PREFIX)/bin
LIBDIR    ?= $(PREFIX)/lib
MANDIR    ?= $(PREFIX)/share/man
INCLUDEDIR ?= $(PREFIX)/include
PKGCONFIGDIR ?= $(LIBDIR)/pkgconfig
DESTDIR   ?=
PKG_CONFIG ?= pkg-config
CC        ?= cc
CXX       ?= c++

# CFLAGS/CXXFLAGS/LDFLAGS belong to the user; our flags go in separate variables.
CFLAGS    ?= -O2 -g
CXXFLAGS  ?= -O2 -g
LDFLAGS   ?=

B := build
Q := $(if $(V),,@)

WARN      := -Wall -Wextra -Wshadow -Wpointer-arith -Wcast-align -Wformat=2 \
             -Wundef -Wvla -Wno-unused-parameter
CWARN     := $(WARN) -Wstrict-prototypes -Wmissing-prototypes -Werror=implicit-function-declaration
EXR_CFLAGS := $(shell $(PKG_CONFIG) --cflags OpenEXR 2>/dev/null || echo -I/usr/include/OpenEXR)
EXR_LIBS   := -lOpenEXRCore-3_1
OSMESA_LIBS := $(shell $(PKG_CONFIG) --libs osmesa 2>/dev/null || echo -lOSMesa)
EGL_LIBS   := $(shell $(PKG_CONFIG) --libs egl 2>/dev/null || echo -lEGL)
# both GL back ends (core/context.c), chosen at run time
GL_LIBS    := $(OSMESA_LIBS) $(EGL_LIBS)
OIIO_LIBS  := $(shell $(PKG_CONFIG) --libs OpenImageIO 2>/dev/null || echo -lOpenImageIO -lOpenImageIO_Util)
IMG_LIBS   := $(shell $(PKG_CONFIG) --libs libpng 2>/dev/null || echo -lpng16) -ljpeg
GLTF_LIBS  := $(shell $(PKG_CONFIG) --libs tinygltf 2>/dev/null || echo -ltinygltf)
DRACO_LIBS := $(shell $(PKG_CONFIG) --libs draco 2>/dev/null || echo -ldraco)
MESHOPT_LIBS := -lmeshoptimizer
# libdeflate: the EXR maps' ZIP chunks (formats/exrzip.c)
DEFLATE_LIBS := $(shell $(PKG_CONFIG) --libs libdeflate 2>/dev/null || echo -ldeflate)

ALL_CPPFLAGS := -D_GNU_SOURCE -DELM_LIBDIR='"$(LIBDIR)/elm"' $(CPPFLAGS)
ALL_CFLAGS   := -std=c11 -fPIC $(CWARN) $(CFLAGS) $(EXTRA_CFLAGS)
ALL_CXXFLAGS := -std=c++17 -fPIC $(WARN) $(CXXFLAGS) $(EXTRA_CFLAGS)
ALL_LDFLAGS  := $(LDFLAGS) $(EXTRA_LDFLAGS)

# ---- sources (explicit lists) -------------------------------------------------
CORE_SRC    := core/status.c core/math.c core/scene.c core/light.c core/params.c \
               core/gl.c core/context.c core/gpu.c core/bake.c core/apply.c core/shade.c core/paper.c core/mem.c \
               core/brdf.c core/tangent.c core/environment.c core/parallel.c core/version.c
FORMATS_SRC := formats/limits.c formats/oiio_load.c formats/atomic.c \
               formats/gltf.cpp formats/gltf_io.c formats/gltf_doc.c formats/gltf_objects.c \
               formats/gltf_mesh.c formats/gltf_scene.c formats/image.c formats/imgdec.c formats/json.c formats/lights.c \
               formats/exr.c formats/exrzip.c formats/half.c formats/png.c formats/peek.c formats/meta.c formats/mapio.c formats/frame.c \
               formats/job.c formats/environment.c formats/gltf_meshopt.c formats/gltf_draco.cpp
OIIO_SRC    := formats/oiio_decode.cpp formats/oiio_png.cpp
BAKE_SRC    := cli/elm-bake.c cli/common.c cli/progress.c cli/report.c cli/plan.c cli/startup.c
APPLY_SRC   := cli/elm-apply.c cli/common.c cli/progress.c cli/report.c cli/startup.c

obj = $(patsubst %,$(B)/%.o,$(basename $(1)))
CORE_OBJ    := $(call obj,$(CORE_SRC))
FORMATS_OBJ := $(call obj,$(FORMATS_SRC))
OIIO_OBJ    := $(call obj,$(OIIO_SRC))
BAKE_OBJ    := $(call obj,$(BAKE_SRC))
APPLY_OBJ   := $(call obj,$(APPLY_SRC))

LIBELM      := $(B)/libelm.a
LIBFORMATS  := $(B)/libelmformats.a
OIIO_SO     := $(B)/elm-oiio.so
PROGRAMS    := $(B)/elm-bake $(B)/elm-apply

TEST_SRC    := $(sort $(wildcard tests/unit/test_*.c))
TEST_BIN    := $(patsubst tests/unit/%.c,$(B)/tests/%,$(TEST_SRC))

# fuzz targets (tests/fuzz/fuzz_*.c): replay drivers and libFuzzer binaries
FUZZ_TARGETS := gltf lights elm image apply
FUZZ_SECONDS ?= 60
FUZZ_CC      ?= clang-14
FUZZ_CXX     ?= clang++-14
FUZZ_B       := $(B)/fuzz
FUZZ_REPLAY  := $(patsubst %,$(B)/tests/test_fuzz_%,$(FUZZ_TARGETS))
FUZZ_BIN     := $(patsubst %,$(B)/fuzz/fuzz_%,$(FUZZ_TARGETS))

LINK_LIBS   := $(LIBFORMATS) $(LIBELM) $(GLTF_LIBS) $(DRACO_LIBS) $(MESHOPT_LIBS) $(EXR_LIBS) $(DEFLATE_LIBS) $(GL_LIBS) $(IMG_LIBS) -lz -ldl -lm -lpthread


.PHONY: faults faults-asan
.PHONY: all test check bench bench-goals bench-quick install install-lib uninstall clean help asan lint-man fuzz fuzz-build fuzz-bins fuzz-replay
all: $(PROGRAMS) $(OIIO_SO)

$(B)/%.o: %.c
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  CC      $<")
	$(Q)$(CC) $(ALL_CPPFLAGS) $(ALL_CFLAGS) $(EXR_CFLAGS) -MMD -MP -c $< -o $@

$(B)/%.o: %.cpp
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  CXX     $<")
	$(Q)$(CXX) $(ALL_CPPFLAGS) $(ALL_CXXFLAGS) -MMD -MP -c $< -o $@

# elm_build_id (core/version.c): a digest of the sources elm-bake's and
# elm-apply's behaviour comes from; build_id.h is rewritten only when it
# changes, so version.o is rebuilt only then.
BUILD_ID_SRC := $(sort $(CORE_SRC) $(FORMATS_SRC) $(OIIO_SRC) $(BAKE_SRC) $(APPLY_SRC) \
                       $(wildcard core/*.h formats/*.h cli/*.h))
ELM_BUILD_ID := $(shell cat $(BUILD_ID_SRC) | sha256sum | cut -c1-12)
$(B)/build_id.h: FORCE
	@mkdir -p $(B)
	@echo '#define ELM_BUILD_ID "$(ELM_BUILD_ID)"' >$@.tmp
	@if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv $@.tmp $@; fi
$(B)/core/version.o: $(B)/build_id.h
$(B)/core/version.o: ALL_CPPFLAGS += -I$(B)
.PHONY: FORCE
FORCE:

$(LIBELM): $(CORE_OBJ)
	$(Q)rm -f $@ && ar rcs $@ $^

$(LIBFORMATS): $(FORMATS_OBJ)
	$(Q)rm -f $@ && ar rcs $@ $^

# INJECT_WRAP=1 (make asan): the fault injector of tests/faults linked into
# elm-bake and elm-apply with --wrap (an LD_PRELOAD one cannot run under
# ASan), elm-oiio.so linked with the same list; inert unless ELM_FAULT or
# ELM_FAULT_LOG is set (tests/faults/inject.cpp).
INJECT_WRAP_SYMS := malloc calloc realloc aligned_alloc memalign posix_memalign strdup strndup realpath \
                    write pwrite pwrite64 writev read pread pread64 open open64 openat openat64 dup pipe \
                    dlopen fsync fdatasync rename renameat linkat link \
                    _Znwm _Znam _ZnwmRKSt9nothrow_t _ZnamRKSt9nothrow_t
comma := ,
INJECT_WRAP_O := $(B)/tests/inject-wrap.o
INJECT_PASS_O := $(B)/tests/inject-pass.o
ifeq ($(INJECT_WRAP),1)
PROG_INJECT   := $(INJECT_WRAP_O) $(patsubst %,-Wl$(comma)--wrap=%,$(INJECT_WRAP_SYMS)) '-Wl,--export-dynamic-symbol=__wrap_*'
OIIO_INJECT   := $(INJECT_PASS_O) $(patsubst %,-Wl$(comma)--wrap=%,$(INJECT_WRAP_SYMS))
PROG_INJECT_DEP := $(INJECT_WRAP_O)
OIIO_INJECT_DEP := $(INJECT_PASS_O)
endif

# The plugin carries its own copy of core/status.c (elm_errorf and the
# status strings): the programs link libelm statically and export nothing.
$(OIIO_SO): $(OIIO_OBJ) $(B)/core/status.o $(B)/core/version.o $(OIIO_INJECT_DEP)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) -shared $(ALL_LDFLAGS) -o $@ $(OIIO_OBJ) $(B)/core/status.o $(B)/core/version.o $(OIIO_INJECT) $(OIIO_LIBS)

$(B)/elm-bake: $(BAKE_OBJ) $(LIBFORMATS) $(LIBELM) $(PROG_INJECT_DEP)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(ALL_LDFLAGS) -o $@ $(BAKE_OBJ) $(PROG_INJECT) $(LINK_LIBS)

$(B)/elm-apply: $(APPLY_OBJ) $(LIBFORMATS) $(LIBELM) $(PROG_INJECT_DEP)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(ALL_LDFLAGS) -o $@ $(APPLY_OBJ) $(PROG_INJECT) $(LINK_LIBS)

# ---- the reference renderer, the error metrics, the Pareto benchmark -------
# ref/: libelmref.a (Embree), separate so that elm-bake and elm-apply do not
# link Embree. Tests that need it are listed in REF_TESTS.
REF_SRC     := ref/ref.c ref/metrics.c core/edges.c
REF_OBJ     := $(call obj,$(REF_SRC))
LIBREF      := $(B)/libelmref.a
EDGES_SO    := $(B)/elm-edges.so
EMBREE_LIBS := -lembree3
REFCLI_OBJ  := $(call obj,cli/elm-ref.c cli/common.c)
PARETO_OBJ  := $(call obj,tests/tools/elm-pareto.c)
REF_TESTS   := $(B)/tests/test_ref $(B)/tests/test_cookie $(B)/tests/test_stress $(B)/tests/test_edges $(B)/tests/test_accuracy \
               $(B)/tests/test_ref_brdf $(B)/tests/test_environment
REF_LIBS    := $(LIBREF) $(LINK_LIBS) $(EMBREE_LIBS)

all: $(B)/elm-ref $(B)/elm-pareto $(EDGES_SO) $(B)/elm-maskdiff

# elm-maskdiff: two masks' differing pixels (tests/cli/edges.sh, bench_edges.sh)
$(B)/elm-maskdiff: $(call obj,tests/tools/elm-maskdiff.c) $(LIBFORMATS) $(LIBELM)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(ALL_LDFLAGS) -o $@ $(call obj,tests/tools/elm-maskdiff.c) $(LINK_LIBS)

# elm-edges.so: elm-apply --edges exact, elm-ref's rays (dlopen'ed, so that
# elm-apply itself does not link Embree); libelm's objects inside, hidden.
# Its elm_build_id is exported (core/version.o given as an object): the
# loader refuses a plugin of another build (formats/oiio_load.c).
$(EDGES_SO): $(call obj,core/edges.c ref/ref.c core/version.c) $(LIBELM)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) -shared $(ALL_LDFLAGS) -Wl,--exclude-libs,ALL -o $@ $(call obj,core/edges.c ref/ref.c core/version.c) $(LIBELM) $(EMBREE_LIBS) -lm -lpthread
all: $(B)/elm-ref $(B)/elm-pareto $(B)/elm-compare

# elm-compare: elm_compare on image files, for tests/cli/paper.sh.
$(B)/elm-compare: tests/tools/elm-compare.cpp $(LIBREF) $(LIBELM) ref/ref.h
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  CXX-LD  $@")
	$(Q)$(CXX) $(ALL_CPPFLAGS) $(ALL_CXXFLAGS) -o $@ $< $(LIBREF) $(LIBELM) $(ALL_LDFLAGS) $(OIIO_LIBS) -lm

$(LIBREF): $(REF_OBJ)
	$(Q)rm -f $@ && ar rcs $@ $^

$(B)/elm-ref: $(REFCLI_OBJ) $(LIBREF) $(LIBFORMATS) $(LIBELM)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(ALL_LDFLAGS) -o $@ $(REFCLI_OBJ) $(REF_LIBS)

$(B)/elm-pareto: $(PARETO_OBJ) $(LIBREF) $(LIBFORMATS) $(LIBELM)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(ALL_LDFLAGS) -o $@ $(PARETO_OBJ) $(REF_LIBS)

$(REF_TESTS): $(B)/tests/%: tests/unit/%.c $(LIBREF) $(LIBFORMATS) $(LIBELM) tests/unit/check.h
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  TEST-LD $@")
	$(Q)$(CC) $(ALL_CPPFLAGS) $(ALL_CFLAGS) $(EXR_CFLAGS) -MMD -MP -c $< -o $@.o
	$(Q)$(CXX) $(ALL_LDFLAGS) -o $@ $@.o $(REF_LIBS)

# Benchmark tools (tests/tools): micro-benchmarks and the bare-OSMesa floor.
$(B)/elm-speed: tests/tools/elm-speed.c $(LIBFORMATS) $(LIBELM)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) $(ALL_CPPFLAGS) $(ALL_CFLAGS) $(EXR_CFLAGS) -o $@.o -c $<
	$(Q)$(CXX) $(ALL_LDFLAGS) -o $@ $@.o $(LINK_LIBS)

$(B)/bare-osmesa: tests/tools/bare-osmesa.c
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) $(ALL_CPPFLAGS) $(ALL_CFLAGS) -o $@ $< $(OSMESA_LIBS)

$(B)/bare-egl: tests/tools/bare-egl.c
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) $(ALL_CPPFLAGS) $(ALL_CFLAGS) -o $@ $< $(EGL_LIBS)

all: $(B)/elm-speed $(B)/bare-osmesa $(B)/bare-egl

# make bench-quick: the Pareto benchmark on the sample scene, under a minute.
bench-quick: $(B)/elm-pareto $(OIIO_SO)
	$(Q)QUICK=1 sh tests/bench_pareto.sh $(B)

$(B)/tests/%: tests/unit/%.c $(LIBFORMATS) $(LIBELM) tests/unit/check.h
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  TEST-LD $@")
	$(Q)$(CC) $(ALL_CPPFLAGS) $(ALL_CFLAGS) $(EXR_CFLAGS) -MMD -MP -c $< -o $@.o
	$(Q)$(CXX) $(ALL_LDFLAGS) -o $@ $@.o $(LINK_LIBS)

# The fault injector of tests/faults (LD_PRELOAD), never sanitized itself.
INJECT_SO   := $(B)/tests/libelm-inject.so
$(INJECT_SO): tests/faults/inject.cpp
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) -std=c++17 -O1 -g -fPIC -shared $(WARN) -o $@ $< -ldl -lpthread
$(INJECT_WRAP_O): tests/faults/inject.cpp
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  CXX     $@")
	$(Q)$(CXX) -std=c++17 -O1 -g -fPIC -DELM_INJECT_WRAP $(WARN) -c -o $@ $<
$(INJECT_PASS_O): tests/faults/inject.cpp
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  CXX     $@")
	$(Q)$(CXX) -std=c++17 -O1 -g -fPIC -DELM_INJECT_WRAP -DELM_INJECT_PASSTHRU $(WARN) -c -o $@ $<

# ---- tests ------------------------------------------------------------------
# Unit tests (tests/unit), CLI tests (tests/cli); one summary line at the end.
test check: all $(TEST_BIN) $(FUZZ_REPLAY) $(INJECT_SO)
	$(Q)sh tests/run.sh $(B)

# Every fault point of elm's own calls (tests/faults/run.sh full; slow).
faults: all $(INJECT_SO)
	$(Q)sh tests/faults/run.sh $(B) full

# The same suite under AddressSanitizer + UndefinedBehaviorSanitizer (the
# fault injector linked into the programs: INJECT_WRAP).
ASAN_ENV  := ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp:print_suppressions=0 \
	     UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ASAN_MAKE := $(MAKE) B=build-asan INJECT_WRAP=1 EXTRA_CFLAGS="-O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" \
	     EXTRA_LDFLAGS="-fsanitize=address,undefined"
asan:
	$(ASAN_ENV) $(ASAN_MAKE) test

# Every fault point of elm's own calls under ASan + UBSan (slow: about
# 600 runs of a sanitized bake or apply).
faults-asan:
	$(ASAN_ENV) $(ASAN_MAKE) faults

# ---- fuzzing ----------------------------------------------------------------
# libFuzzer targets, tests/fuzz/fuzz_*.c. Built with the normal compiler they
# are replay drivers, build/tests/test_fuzz_* (part of `make test`), that run
# the committed corpus and regressions. `make fuzz` builds them with clang,
# libFuzzer, ASan and UBSan into $(B)/fuzz/ and runs each for FUZZ_SECONDS
# on a seed corpus assembled at run time (tests/fuzz/seeds.sh).
$(B)/tests/test_fuzz_%: tests/fuzz/fuzz_%.c tests/fuzz/fuzz.h $(LIBFORMATS) $(LIBELM)
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  TEST-LD $@")
	$(Q)$(CC) $(ALL_CPPFLAGS) $(ALL_CFLAGS) $(EXR_CFLAGS) -MMD -MP -c $< -o $@.o
	$(Q)$(CXX) $(ALL_LDFLAGS) -o $@ $@.o $(LINK_LIBS)

# Inside the sub-make of fuzz-build (B = build/fuzz, clang, sanitizers on).
$(B)/fuzz/fuzz_%: tests/fuzz/fuzz_%.c tests/fuzz/fuzz.h $(LIBFORMATS) $(LIBELM)
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  FUZZ-LD $@")
	$(Q)$(CC) -DELM_LIBFUZZER $(ALL_CPPFLAGS) $(ALL_CFLAGS) $(EXR_CFLAGS) -fsanitize=fuzzer -MMD -MP -c $< -o $@.o
	$(Q)$(CXX) $(ALL_LDFLAGS) -fsanitize=fuzzer -o $@ $@.o $(LINK_LIBS)

fuzz-bins: $(FUZZ_BIN) $(OIIO_SO)

fuzz-build:
	$(Q)$(MAKE) --no-print-directory B=$(FUZZ_B) CC=$(FUZZ_CC) CXX=$(FUZZ_CXX) \
	    EXTRA_CFLAGS="-O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -Wno-format-nonliteral" \
	    EXTRA_LDFLAGS="-fsanitize=address,undefined" fuzz-bins

# Each target for FUZZ_SECONDS (FUZZ_JOBS at once, default: the processor
# count); fails on any crash, leak, sanitizer report, harness check, timeout
# or memory blow-up, leaving the input in $(FUZZ_B)/artifacts/TARGET/.
fuzz: all fuzz-build
	$(Q)sh tests/fuzz/run.sh $(FUZZ_B) $(B) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

# The replay drivers alone (also run by `make test`).
fuzz-replay: all $(FUZZ_REPLAY)
	$(Q)for t in $(FUZZ_REPLAY); do $$t >$$t.log 2>&1 || { cat $$t.log; echo "FAILED: $$t"; exit 1; }; tail -n 1 $$t.log; done

# bench-goals: issue 13's figures only, each against its goal (ratios in
# the same run, medians of RUNS >= 5, load averages, the memcpy rate)
bench-goals: all
	$(Q)sh tests/bench_shade.sh $(B)
	$(Q)sh tests/bench_speed.sh $(B)

bench: all
	$(Q)sh tests/bench.sh $(B)
	$(Q)sh tests/bench_apply.sh $(B)
	$(Q)sh tests/bench_edges.sh $(B)
	$(Q)sh tests/bench_viewdep.sh $(B)
	$(Q)sh tests/bench_shade.sh $(B)
	$(Q)sh tests/bench_speed.sh $(B)
	$(Q)sh tests/bench_pareto.sh $(B)

lint-man:
	$(Q)mandoc -T lint -W warning man/*.1 man/*.3 man/*.5

# ---- install ----------------------------------------------------------------
install: all install-lib
	install -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(LIBDIR)/elm $(DESTDIR)$(MANDIR)/man1
	install -m 755 $(PROGRAMS) $(DESTDIR)$(BINDIR)/
	install -m 644 $(OIIO_SO) $(DESTDIR)$(LIBDIR)/elm/
	install -m 644 $(EDGES_SO) $(DESTDIR)$(LIBDIR)/elm/
	install -m 644 man/elm-bake.1 $(DESTDIR)$(MANDIR)/man1/
	install -m 755 $(B)/elm-ref $(DESTDIR)$(BINDIR)/
	install -m 644 man/elm-ref.1 $(DESTDIR)$(MANDIR)/man1/
	install -m 644 man/elm-apply.1 $(DESTDIR)$(MANDIR)/man1/

uninstall:
	rm -f $(DESTDIR)$(BINDIR)/elm-bake $(DESTDIR)$(LIBDIR)/elm/elm-oiio.so \
	      $(DESTDIR)$(MANDIR)/man1/elm-bake.1
	rm -f $(DESTDIR)$(BINDIR)/elm-apply $(DESTDIR)$(MANDIR)/man1/elm-apply.1
	rm -f $(DESTDIR)$(BINDIR)/elm-ref $(DESTDIR)$(MANDIR)/man1/elm-ref.1
	rm -f $(LIB_INSTALLED)
	-rmdir $(DESTDIR)$(INCLUDEDIR)/elm
	rm -f $(DESTDIR)$(LIBDIR)/elm/elm-edges.so
	-rmdir $(DESTDIR)$(LIBDIR)/elm

# The library (elm(3)): static archives, the public headers under
# $(INCLUDEDIR)/elm/ (formats.h's include of "../core/elm.h" becomes the
# installed "elm.h"), elm.pc, the section 3 and 5 pages.
PUBLIC_HEADERS := core/elm.h formats/formats.h formats/job.h
PC_MODULES     := osmesa egl tinygltf draco zlib libpng libjpeg libdeflate
PC_REQUIRES    = $(foreach m,$(PC_MODULES),$(if $(shell $(PKG_CONFIG) --exists $(m) && echo y),$(m)))
PC_FALLBACK    = $(if $(filter osmesa,$(PC_REQUIRES)),,$(OSMESA_LIBS)) $(if $(filter egl,$(PC_REQUIRES)),,$(EGL_LIBS)) $(if $(filter tinygltf,$(PC_REQUIRES)),,$(GLTF_LIBS)) \
                  $(if $(filter zlib,$(PC_REQUIRES)),,-lz) $(if $(filter libpng,$(PC_REQUIRES)),,-lpng16) \
                  $(if $(filter libjpeg,$(PC_REQUIRES)),,-ljpeg) $(if $(filter draco,$(PC_REQUIRES)),,$(DRACO_LIBS)) \
                  $(if $(filter libdeflate,$(PC_REQUIRES)),,-ldeflate) \
                  $(MESHOPT_LIBS)
LIB_INSTALLED  := $(DESTDIR)$(LIBDIR)/libelm.a $(DESTDIR)$(LIBDIR)/libelmformats.a \
                  $(patsubst %,$(DESTDIR)$(INCLUDEDIR)/elm/%,$(notdir $(PUBLIC_HEADERS))) \
                  $(DESTDIR)$(PKGCONFIGDIR)/elm.pc $(DESTDIR)$(MANDIR)/man3/elm.3 $(DESTDIR)$(MANDIR)/man5/elm.5

# A directory under PREFIX as ${prefix}/..., so that the installed tree
# can move (a new prefix=, or pkg-config --define-prefix).
pc_rel         = $(patsubst $(PREFIX)/%,$${prefix}/%,$(1))
ELM_VERSION    = $(shell sed -n 's/^\#define ELM_VERSION_STRING "\(.*\)"/\1/p' core/elm.h)

# elm.pc is written on every install: PREFIX and LIBDIR may differ each time.
install-lib: $(LIBELM) $(LIBFORMATS)
	@mkdir -p $(B)
	$(Q)printf '%s\n' 'prefix=$(PREFIX)' 'libdir=$(call pc_rel,$(LIBDIR))' 'includedir=$(call pc_rel,$(INCLUDEDIR))' \
	    '# elm-oiio.so, loaded at run time for textures other than PNG and JPEG' 'oiiodir=$${libdir}/elm' '' \
	    'Name: elm' 'Description: Extended Light Maps: bake and apply shadow-casting light maps (static; link with --static)' \
	    'Version: $(ELM_VERSION)' 'Cflags: -I$${includedir}' 'Libs: -L$${libdir} -lelmformats -lelm' \
	    'Requires.private: $(PC_REQUIRES)' \
	    'Libs.private: $(strip $(PC_FALLBACK) $(EXR_LIBS) -ldl -lpthread -lm -lstdc++)' >$(B)/elm.pc
	install -d $(DESTDIR)$(LIBDIR) $(DESTDIR)$(INCLUDEDIR)/elm $(DESTDIR)$(PKGCONFIGDIR) \
	           $(DESTDIR)$(MANDIR)/man3 $(DESTDIR)$(MANDIR)/man5
	install -m 644 $(LIBELM) $(LIBFORMATS) $(DESTDIR)$(LIBDIR)/
	install -m 644 core/elm.h formats/job.h $(DESTDIR)$(INCLUDEDIR)/elm/
	sed 's|#include "../core/elm.h"|#include "elm.h"|' formats/formats.h >$(DESTDIR)$(INCLUDEDIR)/elm/formats.h
	chmod 644 $(DESTDIR)$(INCLUDEDIR)/elm/formats.h
	install -m 644 $(B)/elm.pc $(DESTDIR)$(PKGCONFIGDIR)/
	install -m 644 man/elm.3 $(DESTDIR)$(MANDIR)/man3/
	install -m 644 man/elm.5 $(DESTDIR)$(MANDIR)/man5/

clean:
	rm -rf build build-asan

help:
	@echo "elm targets:"
	@echo "  all        build elm-bake, elm-apply, libelm.a and elm-oiio.so into $(B)/ (default)"
	@echo "  test       build and run the unit and CLI tests (summary: N passed, N failed)"
	@echo "  asan       the test suite under ASan+UBSan, in build-asan/"
	@echo "  faults     fault injection at every allocation, write, read, open, fsync, rename (slow)"
	@echo "  faults-asan  the same under ASan+UBSan, in build-asan/ (slower)"
	@echo "  fuzz       libFuzzer+ASan+UBSan on each fuzz target for FUZZ_SECONDS (60), in build/fuzz/"
	@echo "  fuzz-replay  run the fuzz corpus and regressions without libFuzzer (part of test)"
	@echo "  bench      benchmarks: medians of repeated runs, ratios to a baseline"
	@echo "  bench-goals issue 13's speed figures only, each against its goal"
	@echo "  bench-quick the Pareto benchmark (time against error) on the sample scene, < 1 min"
	@echo "  lint-man   mandoc -T lint on the man pages"
	@echo "  install    install the programs and the library into DESTDIR/PREFIX"
	@echo "             (BINDIR, LIBDIR, INCLUDEDIR, PKGCONFIGDIR, MANDIR; see elm(3))"
	@echo "  uninstall  remove what install installed"
	@echo "  clean      remove build outputs"
	@echo "variables: CC CXX CFLAGS CXXFLAGS LDFLAGS PREFIX DESTDIR V=1 (verbose)"

-include $(shell find $(B) -name '*.d' 2>/dev/null)
