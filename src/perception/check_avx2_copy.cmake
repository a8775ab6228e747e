# Fails unless the AVX2 copy of the stages (OBJECT) is safe to link into a baseline x86-64 program: no
# section that runs code at start-up, and no global symbol but the _avx2 entries.
execute_process(COMMAND ${READELF} -S -W ${OBJECT} OUTPUT_VARIABLE sections COMMAND_ERROR_IS_FATAL ANY)
if(sections MATCHES "\\.(init_array|ctors|preinit_array)")
  message(FATAL_ERROR "${OBJECT}: the AVX2 copy has a static initialiser")
endif()
execute_process(COMMAND ${NM} --defined-only --extern-only ${OBJECT} OUTPUT_VARIABLE globals
  COMMAND_ERROR_IS_FATAL ANY)
string(REGEX REPLACE "[^\n]* [A-Za-z] [^\n]*_avx2E[^\n]*\n" "" others "${globals}")
if(NOT others STREQUAL "")
  message(FATAL_ERROR "${OBJECT}: global symbols besides the _avx2 entries:\n${others}")
endif()
string(REGEX MATCHALL "_avx2E" entries "${globals}")
list(LENGTH entries n)
if(NOT n EQUAL 4)
  message(FATAL_ERROR "${OBJECT}: ${n} _avx2 entries, expected 4 (filter_field, fit, label, classify)")
endif()
