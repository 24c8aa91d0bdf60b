# HIL target firmware (c_src/hil/README.md, "Firmware"). Included by the
# top-level Makefile (c_src/*/*.mk: so this file sits here, next to hil.mk,
# and its sources in c_src/hil/firmware/).
#   make firmware                      build/firmware/<C>-due.bin, <C>-qemu.elf; prints sizes
#   make flash-due PORT=/dev/ttyACM0   [CONTROLLER=PIDScheduler] with bossac
#   make flash-due CONTROLLER=AVSAPlant  the rig firmware (c_src/hil/rig/README.md)
#   FW_BAUD=230400 make firmware       another link speed (the proxy's `baud` must match)
#   FW_KEY_FILE=link.key make firmware  the link key built in (the proxy's key_file the same file)

FIRMWARE_DIR := build/firmware
FW_BAUD ?= 115200
CONTROLLER ?= PIDScheduler
PORT ?= /dev/ttyACM0

.PHONY: firmware flash-due

firmware:
	$(PYTHON3) c_src/hil/firmware/build_firmware.py $(HIL_CONTROLLERS) $(HIL_PLANTS) --out $(FIRMWARE_DIR) \
	    --baud $(FW_BAUD) $(if $(FW_KEY_FILE),--key-file $(FW_KEY_FILE)) --werror

# The Due's programming port: opening it at 1200 baud erases the chip and starts
# its SAM-BA boot loader; bossac writes the flash, boots from it (-b) and resets (-R).
flash-due: firmware
	@command -v bossac >/dev/null || { echo "bossac not found: apt-get install bossa-cli"; exit 1; }
	@test -f $(FIRMWARE_DIR)/$(CONTROLLER)-due.bin || { echo "no firmware for CONTROLLER=$(CONTROLLER):" \
	    "one of $(notdir $(HIL_CONTROLLERS) $(HIL_PLANTS)) (AVSAPlant: the rig)"; exit 1; }
	stty -F $(PORT) 1200 && sleep 1
	bossac --port=$(notdir $(PORT)) --usb-port=false -e -w -v -b $(FIRMWARE_DIR)/$(CONTROLLER)-due.bin -R
