"""XML namespaces and fixed names of SSP 1.0 as written and read here."""

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
SSB = "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"
# The Open Simulation Platform's annotation: libcosim reads its step size from it.
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_TYPE = "com.opensimulationplatform"
# Ours: the master algorithm and step of the run the archive was exported from.
VSA = "urn:vsa-cosim:ssp-annotations:1"
VSA_TYPE = "org.vsa-cosim.experiment"

# Prefixes as libcosim expects them: its parser matches "ssd:...", not namespaces.
PREFIXES = {"ssd": SSD, "ssc": SSC, "ssv": SSV, "osp": OSP, "vsa": VSA}

SSD_NAME = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def q(ns, tag):
    """ElementTree/lxml name of tag in namespace ns."""
    return f"{{{ns}}}{tag}"
