# SPDX-License-Identifier: MIT
# Installation as a system service: binaries, systemd units, udev rules, sysusers, an example
# configuration, man pages (generated from each program's --help by help2man, so they never
# drift from the options) and an uninstall target. The tree is listed in docs/install.md.
include(GNUInstallDirs)

install(TARGETS calibd RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
install(TARGETS calibctl mock_device RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

configure_file(systemd/calibd.service.in ${CMAKE_CURRENT_BINARY_DIR}/calibd.service @ONLY)
set(CALIB_SYSTEMD_UNIT_DIR lib/systemd/system CACHE STRING "systemd system unit folder, relative to the prefix")
set(CALIB_UDEV_RULES_DIR lib/udev/rules.d CACHE STRING "udev rules folder, relative to the prefix")
set(CALIB_SYSUSERS_DIR lib/sysusers.d CACHE STRING "sysusers.d folder, relative to the prefix")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/calibd.service systemd/calibd.socket DESTINATION ${CALIB_SYSTEMD_UNIT_DIR})
install(FILES udev/70-calibd.rules DESTINATION ${CALIB_UDEV_RULES_DIR})
install(FILES sysusers/calibd.conf DESTINATION ${CALIB_SYSUSERS_DIR})
install(FILES config/calibd.json DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/calibd)
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

find_program(CALIB_HELP2MAN help2man)
if(CALIB_HELP2MAN)
  set(_man_pages)
  foreach(entry "calibd:8:calibration station daemon" "calibctl:1:client of calibd and offline solver"
                "mock_device:1:simulated IMU for calibd")
    string(REPLACE ":" ";" parts "${entry}")
    list(GET parts 0 prog)
    list(GET parts 1 section)
    list(GET parts 2 summary)
    set(page ${CMAKE_CURRENT_BINARY_DIR}/man/${prog}.${section})
    add_custom_command(OUTPUT ${page}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/man
      COMMAND ${CALIB_HELP2MAN} --no-info --section=${section} --name=${summary}
              --version-string=${PROJECT_VERSION} --include=${CMAKE_CURRENT_SOURCE_DIR}/man/${prog}.h2m
              --output=${page} $<TARGET_FILE:${prog}>
      DEPENDS ${prog} ${CMAKE_CURRENT_SOURCE_DIR}/man/${prog}.h2m
      COMMENT "man page ${prog}(${section})" VERBATIM)
    install(FILES ${page} DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section})
    list(APPEND _man_pages ${page})
  endforeach()
  add_custom_target(calib_man_pages ALL DEPENDS ${_man_pages})
else()
  message(WARNING "help2man not found: man pages are neither built nor installed (tools/install-deps.sh installs it)")
endif()

add_custom_target(uninstall
  COMMAND ${CMAKE_COMMAND} -DMANIFEST=${PROJECT_BINARY_DIR}/install_manifest.txt -P ${CMAKE_CURRENT_SOURCE_DIR}/uninstall.cmake
  COMMENT "removing what the last cmake --install wrote (install_manifest.txt)")
