# The one object rule of the flight library (fsw/src/*.c), for every build of it: the host variants
# (mk/fsw.mk), the -fPIC objects of the CAN node and in-process libraries (mk/can.mk), the cross
# targets (mk/cross.mk) and the fuzzers (mk/fuzz.mk). The Makefile includes this file before the
# other fragments, which use it.
#
#   $(eval $(call fsw_objects,NAME,CC,CFLAGS,DIR,SOURCES[,ORDER_ONLY[,SAY]]))
#
# compiles each fsw/src/X.c of SOURCES as `CC CFLAGS -c fsw/src/X.c -o DIR/X.o`, every object
# depending on its source and every flight header (FSW_HDR), after the ORDER_ONLY prerequisites
# (a toolchain check) and the folder DIR, which it creates. NAME_OBJ is the list of objects. With
# SAY (a label, e.g. CC) the build prints "  CC  DIR/X.o" instead of the command unless V=1. The
# dependency files that -MMD in CFLAGS leaves in DIR are included. Pass what must be expanded when
# the rule runs, such as a compiler that a command-line variable chooses, as $$(VAR).
#
# Every variant compiles FSW_SRC, the whole folder, except where a source list filters it
# (CROSS_EXCLUDE): a new file in fsw/src is in every build with no rule to edit.
FSW_WARN := -std=c99 -pedantic -Wall -Wextra -Wconversion -Wdouble-promotion -Wshadow -Werror
FSW_SRC  := $(sort $(wildcard fsw/src/*.c))

# Short build lines ("  CC  build/cross/obj/x.o"); make V=1 prints the full commands.
fsw_say = $(if $(filter 1,$(V)),,@echo "  $(1)	$@";)

define fsw_objects
$(1)_OBJ := $(patsubst fsw/src/%.c,$(4)/%.o,$(5))
$$($(1)_OBJ): $(4)/%.o: fsw/src/%.c $$(FSW_HDR) | $(6) $(4)
	$(if $(7),$$(call fsw_say,$(7)))$(2) $(3) -c $$< -o $$@
$(4):
	mkdir -p $$@
-include $(wildcard $(4)/*.d)
endef
