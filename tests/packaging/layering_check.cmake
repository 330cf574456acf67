# The dependency direction of the library's folders (docs/architecture.md §1), checked on the
# #include lines of every header under include/localsigma. Run with `cmake -D... -P`.
#
#   core → bsdf → sigma → hslt, and io on top: a header may include headers of its own folder and
#   of the folders before it only; the umbrella headers (localsigma.hpp, hslt.hpp) anything but
#   io/. Quoted includes are resolved against the including header's folder, <localsigma/…>
#   against INCLUDE_DIR; other includes (the standard library, GLM, nlohmann_json) are not the
#   library's and are skipped.
#
#   MODE=check     check INCLUDE_DIR (the directory holding localsigma/); fails listing every
#                  include that points the wrong way.
#   MODE=selftest  build a small tree with two wrong-way includes (bsdf/ → io/, core/ → sigma/)
#                  and one allowed one in WORK_DIR and require the check to report exactly the two.
cmake_minimum_required(VERSION 3.25)

set(_folders core bsdf sigma hslt io)

# Rank of a path relative to <root>/localsigma: its folder's position in _folders; a top-level
# header is ranked with hslt (it may include everything but io). -1: not one of the library's.
function(_rank rel out)
  if(rel MATCHES "^([^/]+)/")
    list(FIND _folders "${CMAKE_MATCH_1}" r)
  elseif(rel MATCHES "^[^/]+\\.hpp$")
    set(r 3)
  else()
    set(r -1)
  endif()
  set(${out} ${r} PARENT_SCOPE)
endfunction()

# Sets <out> to the list of violations "<header> includes <target>" under <root>/localsigma and
# <count> to the number of headers read.
function(_check_tree root out count)
  file(GLOB_RECURSE headers RELATIVE "${root}/localsigma" "${root}/localsigma/*.hpp")
  list(SORT headers)
  list(LENGTH headers n)
  set(bad "")
  foreach(h IN LISTS headers)
    _rank("${h}" hr)
    if(hr LESS 0)
      continue()
    endif()
    get_filename_component(hdir "${root}/localsigma/${h}" DIRECTORY)
    file(STRINGS "${root}/localsigma/${h}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
    foreach(line IN LISTS lines)
      if(line MATCHES "#[ \t]*include[ \t]*\"([^\"]+)\"")
        get_filename_component(target "${CMAKE_MATCH_1}" ABSOLUTE BASE_DIR "${hdir}")
      elseif(line MATCHES "#[ \t]*include[ \t]*<(localsigma/[^>]+)>")
        set(target "${root}/${CMAKE_MATCH_1}")
      else()
        continue()
      endif()
      file(RELATIVE_PATH trel "${root}/localsigma" "${target}")
      if(trel MATCHES "^\\.\\./")
        continue()  # outside the library
      endif()
      _rank("${trel}" tr)
      if(tr GREATER hr)
        list(APPEND bad "${h} includes ${trel}")
      endif()
    endforeach()
  endforeach()
  set(${out} "${bad}" PARENT_SCOPE)
  set(${count} ${n} PARENT_SCOPE)
endfunction()

if(MODE STREQUAL "check")
  _check_tree("${INCLUDE_DIR}" bad n)
  if(n LESS 20)
    message(FATAL_ERROR "layering check: only ${n} headers under ${INCLUDE_DIR}/localsigma (wrong INCLUDE_DIR?)")
  endif()
  if(bad)
    list(JOIN bad "\n  " text)
    message(FATAL_ERROR "headers that include against the direction core -> bsdf -> sigma -> hslt -> io "
                        "(docs/architecture.md):\n  ${text}")
  endif()
  message(STATUS "layering check: ${n} headers, every include points core -> bsdf -> sigma -> hslt -> io")
elseif(MODE STREQUAL "selftest")
  set(r "${WORK_DIR}/layering_selftest")
  file(REMOVE_RECURSE "${r}")
  file(WRITE "${r}/localsigma/io/format.hpp" "#pragma once\n")
  file(WRITE "${r}/localsigma/sigma/estimator.hpp" "#pragma once\n#include \"../bsdf/model.hpp\"\n")
  file(WRITE "${r}/localsigma/bsdf/model.hpp" "#pragma once\n#include <vector>\n#include \"../io/format.hpp\"\n")
  file(WRITE "${r}/localsigma/core/maths.hpp" "#pragma once\n#  include <localsigma/sigma/estimator.hpp>\n")
  _check_tree("${r}" bad n)
  set(expected "bsdf/model.hpp includes io/format.hpp;core/maths.hpp includes sigma/estimator.hpp")
  if(NOT bad STREQUAL expected)
    message(FATAL_ERROR "layering self-test: reported\n  '${bad}'\nexpected\n  '${expected}'")
  endif()
  file(REMOVE_RECURSE "${r}")
  message(STATUS "layering self-test: both wrong-way includes reported, the allowed one not")
else()
  message(FATAL_ERROR "layering_check.cmake: MODE must be check or selftest")
endif()
