# SPDX-License-Identifier: MIT
# Removes every file listed in the install manifest that `cmake --install` wrote (honours DESTDIR).
if(NOT EXISTS "${MANIFEST}")
  message(FATAL_ERROR "no install manifest at ${MANIFEST}: nothing was installed from this build folder")
endif()
file(STRINGS "${MANIFEST}" files)
foreach(f IN LISTS files)
  set(path "$ENV{DESTDIR}${f}")
  if(EXISTS "${path}" OR IS_SYMLINK "${path}")
    file(REMOVE "${path}")
    message(STATUS "removed ${path}")
  endif()
endforeach()
