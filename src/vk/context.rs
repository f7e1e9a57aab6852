//! The Vulkan context: instance (no surface extensions), optional validation with a debug messenger,
//! physical-device choice, one compute queue, the gpu-allocator, and a one-shot command helper.
//!
//! Drop order is explicit (see `Drop for Context`): wait idle, the allocator (it frees its memory
//! blocks through the device), the command pool, the device, the messenger, the instance.

use std::ffi::{c_void, CStr};
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};

use anyhow::{anyhow, bail, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// What to create the context with.
#[derive(Clone, Debug, Default)]
pub struct ContextDesc {
    /// Enable VK_LAYER_KHRONOS_validation and route its messages into [`ValidationLog`]. Also turned on by
    /// the environment variable `ASHLIGHT_VALIDATION=1`.
    pub validation: bool,
    /// `--device INDEX|NAME`: an index into [`list_devices`] or a case-insensitive substring of the name.
    pub device: Option<String>,
    /// Enable VK_KHR_ray_query (with VK_KHR_acceleration_structure and buffer device addresses) where
    /// the device has it, for the ray-query traversal (`--traversal`). Off: the context enables
    /// nothing the software CWBVH does not need.
    pub ray_query: bool,
    /// How kernels read the read-only scene data; None: the device's default
    /// ([`TexelAccess::default_for`]).
    pub texel_access: Option<TexelAccess>,
    /// Keep each traversal stack entry in one 64-bit word where the device has shaderInt64
    /// ([`Limits::shader_int64`]); false: two 32-bit words everywhere (the tests compare the two).
    pub stack_int64: bool,
    /// Scenes of at most this many triangles are traced by testing every triangle, compiled into the
    /// kernel (shaders/bvh/inline.glsl) instead of through the CWBVH; None: the device's default
    /// ([`inline_triangles_default`]); Some(0): never. Ray queries, where enabled, take precedence.
    pub inline_triangles_max: Option<u32>,
    /// Compile the materials and the light-sampling records into the kernel where they are few
    /// (src/inline_scene.rs); None: the device's default (CPU devices yes, GPUs no: not measured).
    pub inline_tables: Option<bool>,
}

/// The largest scene whose triangles the megakernel tests one by one, compiled in, by default: on
/// CPU devices 64 triangles; on GPUs none (not measured there, so they keep the CWBVH). On Mesa 22.3's
/// lavapipe the inline query took 0.53x the CWBVH's render time on the default scene (36 triangles),
/// 0.73x with 60, 0.82x with 96 and 1.12x with 144 (Mesa 25.0: 0.64x, 0.83x, 0.97x, 1.24x), and each
/// triangle lengthens the kernel's compile (both caches cold: +175 ms at 60 triangles, +890 ms at
/// 144); README "Speed: Tiny scenes".
pub fn inline_triangles_default(device_type: vk::PhysicalDeviceType) -> u32 {
    if device_type == vk::PhysicalDeviceType::CPU {
        INLINE_TRIANGLES_CPU_DEFAULT
    } else {
        0
    }
}

/// [`inline_triangles_default`] on CPU devices.
pub const INLINE_TRIANGLES_CPU_DEFAULT: u32 = 64;

/// The most triangles `--traversal inline` compiles into a kernel: the compile grows with them (a
/// 484-triangle scene took 7 s to create its pipeline on lavapipe, one of 1292 triangles 90 s).
pub const INLINE_TRIANGLES_LIMIT: u32 = 512;

/// How kernels read the read-only scene data (BVH nodes, triangles, materials, emitters, textures,
/// media): 32-bit texels through a buffer view, either way bit for bit the same values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TexelAccess {
    /// Uniform texel buffers read with `texelFetch`.
    Sampled,
    /// Storage texel buffers declared `readonly`, read with `imageLoad`. Mesa's gallivm (lavapipe)
    /// emits a texel fetch from any format but RGBA8 as a call to a generated sampling function,
    /// which spills the caller's live vector registers around it (lp_bld_sample_soa.c,
    /// `lp_build_sample_soa`: `use_tex_func`), and emits an image load inline, the same per-lane
    /// loads without the call (`lp_build_img_op_soa`). Needs the storage-texel-buffer format feature
    /// for R32, R32G32 and R32G32B32A32 UINT and R32 SFLOAT, and shaderStorageImageExtendedFormats
    /// (for rg32ui).
    Storage,
}

impl TexelAccess {
    /// The default: storage texel buffers on CPU devices (measured on both lavapipes, README
    /// "Speed"), uniform texel buffers elsewhere (the texture path GPUs are built around; not
    /// measured against storage texel buffers on a GPU yet).
    pub fn default_for(device_type: vk::PhysicalDeviceType) -> TexelAccess {
        if device_type == vk::PhysicalDeviceType::CPU {
            TexelAccess::Storage
        } else {
            TexelAccess::Sampled
        }
    }

    /// The option's spelling (`--texel-access`), as `bench` records it.
    pub fn id(self) -> &'static str {
        match self {
            TexelAccess::Sampled => "sampled",
            TexelAccess::Storage => "storage",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            TexelAccess::Sampled => "uniform texel buffers (texelFetch)",
            TexelAccess::Storage => "storage texel buffers (imageLoad)",
        }
    }

    /// The usage a texel buffer read this way is created with.
    pub fn buffer_usage(self) -> vk::BufferUsageFlags {
        match self {
            TexelAccess::Sampled => vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
            TexelAccess::Storage => vk::BufferUsageFlags::STORAGE_TEXEL_BUFFER,
        }
    }

    /// The descriptor type a texel buffer read this way is bound with.
    pub fn descriptor_type(self) -> vk::DescriptorType {
        match self {
            TexelAccess::Sampled => vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            TexelAccess::Storage => vk::DescriptorType::STORAGE_TEXEL_BUFFER,
        }
    }

    /// The shader defines that select it (shaders/common/texels.glsl): every kernel that reads scene
    /// data is compiled with these, as its buffers are bound to match.
    pub fn defines(self) -> Vec<(String, String)> {
        match self {
            TexelAccess::Sampled => Vec::new(),
            TexelAccess::Storage => vec![("TEXELS_AS_STORAGE_IMAGES".into(), "1".into())],
        }
    }
}

/// The texel formats of scene data, which storage texel access needs the format feature for.
pub const SCENE_TEXEL_FORMATS: [vk::Format; 4] =
    [vk::Format::R32_UINT, vk::Format::R32_SFLOAT, vk::Format::R32G32_UINT, vk::Format::R32G32B32A32_UINT];

/// Messages from the validation layer (warnings and errors), kept for tests to assert on.
#[derive(Default, Debug)]
pub struct ValidationLog {
    messages: Mutex<Vec<String>>,
}

impl ValidationLog {
    pub fn messages(&self) -> Vec<String> {
        self.messages.lock().unwrap().clone()
    }
}

/// A physical device as `ashlight devices` lists it.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub device_type: vk::PhysicalDeviceType,
    pub driver_name: String,
    pub driver_info: String,
    /// VkPhysicalDeviceDriverProperties::driverID.
    pub driver_id: vk::DriverId,
    pub driver_version: u32,
    pub api_version: u32,
    pub vendor_id: u32,
}

impl DeviceInfo {
    /// Mesa's llvmpipe (lavapipe) ends every loop of a kernel invocation once the invocation has run
    /// 65535 loop iterations in all (gallivm's LP_MAX_TGSI_LOOP_ITERATIONS, shared by every loop),
    /// silently: a dispatch must stay under that budget, which the megakernel measures on this driver.
    pub fn has_loop_limiter(&self) -> bool {
        self.driver_id == vk::DriverId::MESA_LLVMPIPE
    }

    pub fn type_name(&self) -> &'static str {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
            vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
            vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
            vk::PhysicalDeviceType::CPU => "CPU",
            _ => "other",
        }
    }

    pub fn api_version_string(&self) -> String {
        let v = self.api_version;
        format!("{}.{}.{}", vk::api_version_major(v), vk::api_version_minor(v), vk::api_version_patch(v))
    }

    /// Driver version in the vendor's encoding (NVIDIA packs 10.8.8.6 bits; Mesa and most others use
    /// Vulkan's major.minor.patch).
    pub fn driver_version_string(&self) -> String {
        let v = self.driver_version;
        if self.vendor_id == 0x10de {
            format!("{}.{}.{}.{}", (v >> 22) & 0x3ff, (v >> 14) & 0xff, (v >> 6) & 0xff, v & 0x3f)
        } else {
            format!("{}.{}.{}", vk::api_version_major(v), vk::api_version_minor(v), vk::api_version_patch(v))
        }
    }

    /// Preference when no --device is given: discrete > integrated > virtual > CPU > other.
    fn rank(&self) -> u32 {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        }
    }
}

impl std::fmt::Display for DeviceInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "[{}] {} ({}), driver {} {} ({}), Vulkan {}",
            self.index,
            self.name,
            self.type_name(),
            self.driver_name,
            self.driver_version_string(),
            self.driver_info,
            self.api_version_string()
        )
    }
}

/// Device limits the renderer checks its requests against.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    pub max_storage_buffer_range: u64,
    pub max_uniform_buffer_range: u64,
    /// Elements one uniform texel buffer view may address (the read-only scene data lives in them).
    pub max_texel_buffer_elements: u64,
    pub max_compute_work_group_count: [u32; 3],
    pub max_push_constants_size: u32,
    /// Nanoseconds per timestamp tick; None when the compute queue has no timestamps.
    pub timestamp_period_ns: Option<f64>,
    /// VK_KHR_shader_clock's subgroup clock is enabled: `ashlight profile` times the megakernel's
    /// stages inside the kernel with it.
    pub shader_clock: bool,
    /// Lanes per subgroup (VkPhysicalDeviceSubgroupProperties::subgroupSize).
    pub subgroup_size: u32,
    /// VK_KHR_ray_query and VK_KHR_acceleration_structure are enabled (asked for by
    /// [`ContextDesc::ray_query`] and present): [`Context::accel`] is then set.
    pub ray_query: bool,
    /// minAccelerationStructureScratchOffsetAlignment (with ray queries).
    pub accel_scratch_alignment: u64,
    /// How kernels read the read-only scene data (asked for by [`ContextDesc::texel_access`], or the
    /// device's default).
    pub texel_access: TexelAccess,
    /// shaderInt64 is enabled: the traversal stack keeps each entry in one 64-bit word
    /// (`BVH_STACK_INT64`, shaders/bvh/cwbvh.glsl).
    pub shader_int64: bool,
    /// Scenes of at most this many triangles are traced without a hierarchy, every triangle compiled
    /// into the kernel (asked for by [`ContextDesc::inline_triangles_max`], or the device's default;
    /// 0 when ray queries are enabled).
    pub inline_triangles_max: u32,
    /// The materials and light-sampling records are compiled into the kernel where they are few
    /// (asked for by [`ContextDesc::inline_tables`], or the device's default: CPU devices).
    pub inline_tables: bool,
}

impl Limits {
    /// The shader defines the device's own choices select: how kernels read the scene data (which
    /// must match the descriptor types its texel buffers are bound with) and the traversal stack's
    /// entry type. Every kernel is compiled with these (`shaders::compile`).
    pub fn defines(&self) -> Vec<(String, String)> {
        let mut d = self.texel_access.defines();
        if self.shader_int64 {
            d.push(("BVH_STACK_INT64".into(), "1".into()));
        }
        d
    }
}

pub struct Context {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// The messenger's user data points at this log: it lives (in its Arc) until after the messenger.
    validation_log: Option<Arc<ValidationLog>>,
    pub physical_device: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub info: DeviceInfo,
    pub limits: Limits,
    /// VK_KHR_acceleration_structure's functions, when ray queries are enabled.
    pub accel: Option<ash::khr::acceleration_structure::Device>,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    command_pool: vk::CommandPool,
}

unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    let message = if data.is_null() || (*data).p_message.is_null() {
        "(no message)".to_string()
    } else {
        CStr::from_ptr((*data).p_message).to_string_lossy().into_owned()
    };
    let line = format!("[vulkan {severity:?}] {message}");
    eprintln!("{line}");
    if !user.is_null() {
        let log = &*(user as *const ValidationLog);
        log.messages.lock().unwrap().push(line);
    }
    vk::FALSE
}

fn load_entry() -> Result<ash::Entry> {
    unsafe { ash::Entry::load() }.map_err(|e| {
        anyhow!("cannot load the Vulkan loader (libvulkan.so.1): {e}; install libvulkan1 and a driver such as mesa-vulkan-drivers")
    })
}

fn create_instance(entry: &ash::Entry, validation: bool) -> Result<ash::Instance> {
    let app_name = c"ashlight";
    let app = vk::ApplicationInfo::default()
        .application_name(app_name)
        .application_version(vk::make_api_version(0, 0, 1, 0))
        .engine_name(app_name)
        .api_version(vk::API_VERSION_1_2);
    let mut layers = Vec::new();
    let mut extensions = Vec::new();
    if validation {
        let available = unsafe { entry.enumerate_instance_layer_properties()? };
        let found = available.iter().any(|l| l.layer_name_as_c_str().map(|n| n == VALIDATION_LAYER).unwrap_or(false));
        if !found {
            bail!("validation was requested but VK_LAYER_KHRONOS_validation is not installed (Debian/Ubuntu: apt-get install vulkan-validationlayers)");
        }
        layers.push(VALIDATION_LAYER.as_ptr());
        extensions.push(ash::ext::debug_utils::NAME.as_ptr());
    }
    // Let the loader report portability (non-conformant) drivers too, e.g. MoltenVK.
    let available_ext = unsafe { entry.enumerate_instance_extension_properties(None)? };
    let has_portability = available_ext
        .iter()
        .any(|e| e.extension_name_as_c_str().map(|n| n == ash::khr::portability_enumeration::NAME).unwrap_or(false));
    let mut flags = vk::InstanceCreateFlags::empty();
    if has_portability {
        extensions.push(ash::khr::portability_enumeration::NAME.as_ptr());
        flags |= vk::InstanceCreateFlags::ENUMERATE_PORTABILITY_KHR;
    }
    let info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(&layers)
        .enabled_extension_names(&extensions)
        .flags(flags);
    unsafe { entry.create_instance(&info, None) }.context("vkCreateInstance failed")
}

fn describe(instance: &ash::Instance, index: usize, pd: vk::PhysicalDevice) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let p = props2.properties;
    DeviceInfo {
        index,
        name: p.device_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        device_type: p.device_type,
        driver_name: driver.driver_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        driver_info: driver.driver_info_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        driver_id: driver.driver_id,
        driver_version: p.driver_version,
        api_version: p.api_version,
        vendor_id: p.vendor_id,
    }
}

fn enumerate(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
    let pds = unsafe { instance.enumerate_physical_devices() }.context("vkEnumeratePhysicalDevices failed")?;
    Ok(pds.into_iter().enumerate().map(|(i, pd)| (pd, describe(instance, i, pd))).collect())
}

/// Every Vulkan physical device, as `ashlight devices` prints them.
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    let entry = load_entry()?;
    let instance = create_instance(&entry, false)?;
    let list = enumerate(&instance);
    unsafe { instance.destroy_instance(None) };
    Ok(list?.into_iter().map(|(_, i)| i).collect())
}

fn choose(devices: &[(vk::PhysicalDevice, DeviceInfo)], want: Option<&str>) -> Result<usize> {
    if devices.is_empty() {
        bail!("no Vulkan device found; install a driver (e.g. mesa-vulkan-drivers for lavapipe)");
    }
    let listing = || devices.iter().map(|(_, d)| format!("  {d}")).collect::<Vec<_>>().join("\n");
    match want {
        None => Ok((0..devices.len()).min_by_key(|&i| (devices[i].1.rank(), i)).unwrap()),
        Some(w) => {
            if let Ok(i) = w.parse::<usize>() {
                if i < devices.len() {
                    return Ok(i);
                }
                bail!("--device {i}: no such device index; available devices:\n{}", listing());
            }
            let lw = w.to_lowercase();
            devices
                .iter()
                .position(|(_, d)| d.name.to_lowercase().contains(&lw) || d.driver_name.to_lowercase().contains(&lw))
                .ok_or_else(|| anyhow!("--device {w:?}: no device name matches; available devices:\n{}", listing()))
        }
    }
}

impl Context {
    pub fn new(desc: &ContextDesc) -> Result<Arc<Context>> {
        let validation = desc.validation || std::env::var("ASHLIGHT_VALIDATION").map(|v| v == "1").unwrap_or(false);
        let entry = load_entry()?;
        let instance = create_instance(&entry, validation)?;
        // From here on, failures must destroy the instance: build the rest in a closure.
        match Self::finish(entry.clone(), instance.clone(), validation, desc) {
            Ok(ctx) => Ok(ctx),
            Err(e) => {
                unsafe { instance.destroy_instance(None) };
                Err(e)
            }
        }
    }

    fn finish(
        entry: ash::Entry,
        instance: ash::Instance,
        validation: bool,
        desc: &ContextDesc,
    ) -> Result<Arc<Context>> {
        let mut validation_log = None;
        let mut debug = None;
        if validation {
            let log = Arc::new(ValidationLog::default());
            let du = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(debug_callback))
                .user_data(Arc::as_ptr(&log) as *mut c_void);
            let messenger = unsafe { du.create_debug_utils_messenger(&info, None)? };
            debug = Some((du, messenger));
            validation_log = Some(log);
        }
        let destroy_debug = |debug: &Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>| {
            if let Some((du, m)) = debug {
                unsafe { du.destroy_debug_utils_messenger(*m, None) };
            }
        };

        let devices = match enumerate(&instance) {
            Ok(d) => d,
            Err(e) => {
                destroy_debug(&debug);
                return Err(e);
            }
        };
        let chosen = match choose(&devices, desc.device.as_deref()) {
            Ok(c) => c,
            Err(e) => {
                destroy_debug(&debug);
                return Err(e);
            }
        };
        let (physical_device, info) = devices[chosen].clone();

        let families = unsafe { instance.get_physical_device_queue_family_properties(physical_device) };
        let Some(queue_family) = families.iter().position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE)) else {
            destroy_debug(&debug);
            bail!("device {} has no compute queue", info.name);
        };
        let queue_family = queue_family as u32;
        let props = unsafe { instance.get_physical_device_properties(physical_device) };
        let l = props.limits;
        let timestamp_valid = families[queue_family as usize].timestamp_valid_bits > 0 && l.timestamp_period > 0.0;
        let limits = Limits {
            max_storage_buffer_range: l.max_storage_buffer_range as u64,
            max_uniform_buffer_range: l.max_uniform_buffer_range as u64,
            max_texel_buffer_elements: l.max_texel_buffer_elements as u64,
            max_compute_work_group_count: l.max_compute_work_group_count,
            max_push_constants_size: l.max_push_constants_size,
            timestamp_period_ns: timestamp_valid.then_some(l.timestamp_period as f64),
            shader_clock: false,
            subgroup_size: {
                let mut sub = vk::PhysicalDeviceSubgroupProperties::default();
                let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut sub);
                unsafe { instance.get_physical_device_properties2(physical_device, &mut props2) };
                sub.subgroup_size
            },
            ray_query: false,
            accel_scratch_alignment: 0,
            texel_access: TexelAccess::Sampled,
            shader_int64: false,
            inline_triangles_max: 0,
            inline_tables: false,
        };
        let mut limits = limits;

        // VK_KHR_shader_clock (subgroup scope) where the device has it: only the profiling kernels use it.
        let device_extensions =
            unsafe { instance.enumerate_device_extension_properties(physical_device) }.unwrap_or_default();
        let has_clock_ext = device_extensions
            .iter()
            .any(|e| e.extension_name_as_c_str().map(|n| n == ash::khr::shader_clock::NAME).unwrap_or(false));
        let mut clock_features = vk::PhysicalDeviceShaderClockFeaturesKHR::default();
        if has_clock_ext {
            let mut features2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut clock_features);
            unsafe { instance.get_physical_device_features2(physical_device, &mut features2) };
        }
        limits.shader_clock = has_clock_ext && clock_features.shader_subgroup_clock == vk::TRUE;
        let mut enabled_clock = vk::PhysicalDeviceShaderClockFeaturesKHR::default().shader_subgroup_clock(true);
        let mut device_extension_names =
            if limits.shader_clock { vec![ash::khr::shader_clock::NAME.as_ptr()] } else { Vec::new() };

        // Ray queries (asked for, and present with their features): the extensions they need.
        let has_ext = |name: &CStr| {
            device_extensions.iter().any(|e| e.extension_name_as_c_str().map(|n| n == name).unwrap_or(false))
        };
        let rq_extensions = [
            ash::khr::acceleration_structure::NAME,
            ash::khr::ray_query::NAME,
            ash::khr::deferred_host_operations::NAME,
        ];
        if desc.ray_query && rq_extensions.iter().all(|n| has_ext(n)) {
            let mut accel_f = vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default();
            let mut rq_f = vk::PhysicalDeviceRayQueryFeaturesKHR::default();
            let mut v12 = vk::PhysicalDeviceVulkan12Features::default();
            let mut features2 =
                vk::PhysicalDeviceFeatures2::default().push_next(&mut accel_f).push_next(&mut rq_f).push_next(&mut v12);
            unsafe { instance.get_physical_device_features2(physical_device, &mut features2) };
            if accel_f.acceleration_structure == vk::TRUE
                && rq_f.ray_query == vk::TRUE
                && v12.buffer_device_address == vk::TRUE
            {
                limits.ray_query = true;
                device_extension_names.extend(rq_extensions.iter().map(|n| n.as_ptr()));
                let mut accel_p = vk::PhysicalDeviceAccelerationStructurePropertiesKHR::default();
                let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut accel_p);
                unsafe { instance.get_physical_device_properties2(physical_device, &mut props2) };
                limits.accel_scratch_alignment =
                    accel_p.min_acceleration_structure_scratch_offset_alignment.max(1) as u64;
            }
        }
        let features = unsafe { instance.get_physical_device_features(physical_device) };
        limits.shader_int64 = desc.stack_int64 && features.shader_int64 == vk::TRUE;
        limits.inline_triangles_max = match (limits.ray_query, desc.inline_triangles_max) {
            (true, _) => 0,
            (false, Some(n)) => n.min(INLINE_TRIANGLES_LIMIT),
            (false, None) => inline_triangles_default(info.device_type),
        };
        limits.inline_tables = desc.inline_tables.unwrap_or(info.device_type == vk::PhysicalDeviceType::CPU);
        // Storage texel access where asked for or the device's default, if the device can.
        let storage_texels_possible = features.shader_storage_image_extended_formats == vk::TRUE
            && SCENE_TEXEL_FORMATS.iter().all(|&format| {
                let p = unsafe { instance.get_physical_device_format_properties(physical_device, format) };
                p.buffer_features.contains(vk::FormatFeatureFlags::STORAGE_TEXEL_BUFFER)
            });
        limits.texel_access = match desc.texel_access {
            Some(TexelAccess::Storage) if !storage_texels_possible => {
                destroy_debug(&debug);
                bail!(
                    "--texel-access storage: {} lacks storage texel buffers of the scene's texel formats or shaderStorageImageExtendedFormats (use --texel-access sampled)",
                    info.name
                );
            }
            Some(a) => a,
            None if storage_texels_possible => TexelAccess::default_for(info.device_type),
            None => TexelAccess::Sampled,
        };
        let enabled_features = vk::PhysicalDeviceFeatures::default()
            .shader_storage_image_extended_formats(limits.texel_access == TexelAccess::Storage)
            .shader_int64(limits.shader_int64);
        let mut enabled_accel =
            vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default().acceleration_structure(true);
        let mut enabled_rq = vk::PhysicalDeviceRayQueryFeaturesKHR::default().ray_query(true);
        let mut enabled_v12 = vk::PhysicalDeviceVulkan12Features::default().buffer_device_address(true);

        let priorities = [1.0f32];
        let queue_info =
            [vk::DeviceQueueCreateInfo::default().queue_family_index(queue_family).queue_priorities(&priorities)];
        let mut device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(&device_extension_names)
            .enabled_features(&enabled_features);
        if limits.shader_clock {
            device_info = device_info.push_next(&mut enabled_clock);
        }
        if limits.ray_query {
            device_info =
                device_info.push_next(&mut enabled_accel).push_next(&mut enabled_rq).push_next(&mut enabled_v12);
        }
        let device = match unsafe { instance.create_device(physical_device, &device_info, None) } {
            Ok(d) => d,
            Err(e) => {
                destroy_debug(&debug);
                bail!("vkCreateDevice failed on {}: {e}", info.name);
            }
        };
        let queue = unsafe { device.get_device_queue(queue_family, 0) };

        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device,
            debug_settings: Default::default(),
            buffer_device_address: limits.ray_query,
            allocation_sizes: Default::default(),
        });
        let allocator = match allocator {
            Ok(a) => a,
            Err(e) => {
                unsafe { device.destroy_device(None) };
                destroy_debug(&debug);
                bail!("gpu-allocator: {e}");
            }
        };
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        let command_pool = unsafe { device.create_command_pool(&pool_info, None)? };

        let accel = limits.ray_query.then(|| ash::khr::acceleration_structure::Device::new(&instance, &device));
        Ok(Arc::new(Context {
            entry,
            instance,
            debug,
            validation_log,
            physical_device,
            device,
            queue,
            queue_family,
            info,
            limits,
            accel,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            command_pool,
        }))
    }

    /// Validation messages so far (empty when validation is off).
    pub fn validation_messages(&self) -> Vec<String> {
        self.validation_log.as_ref().map(|l| l.messages()).unwrap_or_default()
    }

    pub fn validation_enabled(&self) -> bool {
        self.validation_log.is_some()
    }

    pub fn allocator(&self) -> std::sync::MutexGuard<'_, Allocator> {
        self.allocator.lock().unwrap()
    }

    /// Allocate a primary command buffer from the context's pool.
    pub fn allocate_command_buffer(&self) -> Result<vk::CommandBuffer> {
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        Ok(unsafe { self.device.allocate_command_buffers(&info)? }[0])
    }

    pub fn free_command_buffer(&self, cmd: vk::CommandBuffer) {
        unsafe { self.device.free_command_buffers(self.command_pool, &[cmd]) };
    }

    /// Record one global memory barrier: what `src_stages` wrote with `src_access` before it is
    /// available to `dst_access` in `dst_stages` after it.
    pub fn record_memory_barrier(
        &self,
        cmd: vk::CommandBuffer,
        (src_stages, src_access): (vk::PipelineStageFlags, vk::AccessFlags),
        (dst_stages, dst_access): (vk::PipelineStageFlags, vk::AccessFlags),
    ) {
        let barrier = [vk::MemoryBarrier::default().src_access_mask(src_access).dst_access_mask(dst_access)];
        unsafe {
            self.device.cmd_pipeline_barrier(
                cmd,
                src_stages,
                dst_stages,
                vk::DependencyFlags::empty(),
                &barrier,
                &[],
                &[],
            )
        };
    }

    /// Record with `f`, submit, and wait for completion (uploads, readbacks, tests).
    pub fn one_shot(&self, f: impl FnOnce(vk::CommandBuffer)) -> Result<()> {
        let cmd = self.allocate_command_buffer()?;
        let result = (|| -> Result<()> {
            unsafe {
                self.device.begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )?;
            }
            f(cmd);
            unsafe { self.device.end_command_buffer(cmd)? };
            self.submit_and_wait(cmd)
        })();
        self.free_command_buffer(cmd);
        result
    }

    /// Submit one command buffer and block until the device has finished it.
    pub fn submit_and_wait(&self, cmd: vk::CommandBuffer) -> Result<()> {
        let fence = unsafe { self.device.create_fence(&vk::FenceCreateInfo::default(), None)? };
        let cmds = [cmd];
        let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
        let r = unsafe {
            self.device
                .queue_submit(self.queue, &submit, fence)
                .and_then(|_| self.device.wait_for_fences(&[fence], true, u64::MAX))
        };
        unsafe { self.device.destroy_fence(fence, None) };
        r.map_err(|e| anyhow!("queue submission failed on {}: {e}", self.info.name))
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        unsafe {
            let _ = self.device.device_wait_idle();
            // The allocator frees its memory blocks through the device: drop it before the device.
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_command_pool(self.command_pool, None);
            self.device.destroy_device(None);
            if let Some((du, m)) = self.debug.take() {
                du.destroy_debug_utils_messenger(m, None);
            }
            self.instance.destroy_instance(None);
        }
        // validation_log is dropped after the messenger that pointed at it.
    }
}
